# Thesis Ch3 section 3.2.3: 12 videos (2 actors x posed/spontaneous x 3), each rated twice.
# The twelve videos are shown twice, in two randomly ordered blocks.
slug: smile-video-pretest
title: "Smile genuineness: recorded smile videos"
description: "The twelve videos are shown twice, in two randomly ordered blocks."
target_participants: 30
consent: "You will watch short clips of a smiling face and rate how genuine each smile looks.\nYour ratings are stored with a random id. Press **Enter** if you agree to take part."
instructions: |
  A genuine smile is one that someone shows when she or he is joyful, happy or amused.
  Press **Space** to play each clip. When it has ended, move the slider with the arrow keys
  (hold **Shift** for steps of 10) from 0 (not genuine) to 100 (genuine) and press **Enter**.
scale:
  type: slider
  min: 0
  max: 100
  labels: [not genuine, genuine]
  question: How genuine did the smile look?
  require_movement: true
playback:
  self_initiated: true
  replays: false
factors:
  - name: actor
    levels: [KB, SD]
  - name: smile_type
    levels: [posed, spontaneous]
stimuli_file: smile-video-pretest.csv
blocks:
  order: random
  repetitions: 2
  shuffle: true
practice:
  stimuli:
    - {id: practice-1, file: practice-1.mp4, make: {model: placeholder}}
    - {id: practice-2, file: practice-2.mp4, make: {model: placeholder}}
clips:
  dir: ../stimuli/clips/smile-video-pretest
  fps: 30
  width: 320
  height: 240
analysis:
  dv: response
  within: [actor, smile_type]
  adjust: tukey
