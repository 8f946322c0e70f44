# Thesis Ch2 Experiment 2 asked as two-alternative forced choice: is the model blink chosen as
# more natural than the linear (SL, AL) and ease-in/ease-out (SL-ease, AL-ease) profiles?
# Every two of the 5 profiles at 9 and 13 frames (30 fps), photoreal character, 2 exemplars:
# 10 pairs x 2 durations x 2 exemplars = 40 trials, each pair in one order (half of them
# shown model-first); the export's chosen_level and unchosen_level feed a Bradley-Terry scale.
slug: blink-profiles-2afc
title: "Blink naturalness, two at a time: model blinks against linear and ease-in/ease-out"
description: "Pairs of blinks that differ in profile only; the participant picks the more natural one."
target_participants: 30
consent: "You will watch pairs of short clips of an animated face blinking and say which blink of each pair looks more natural.\nYour choices are stored with a random id. Press **Enter** if you agree to take part."
instructions: |
  Each trial plays two clips, one after the other. Press **Space** to play them. When both have
  ended, choose the blink that looked more natural: **1** (or **F**) for the first, **2** (or
  **J**) for the second.
trial: choice
choice:
  question: Which blink looked more natural?
  presentation: sequential
  gap_ms: 600
pairs:
  compare: profile
  counterbalance: false
playback:
  self_initiated: true
  replays: false
factors:
  - name: profile
    levels: [model, SL, AL, SL-ease, AL-ease]
  - name: duration
    levels: ["9", "13"]
stimuli_file: blink-profiles-2afc.csv
blocks:
  shuffle: true
practice:
  # Exemplars the study does not use, at a duration it does not show.
  stimuli:
    - {id: practice-model, file: practice-model.mp4, make: {model: blink, profile: model, duration_frames: 11, character: photoreal, exemplar: 6, amplitude: FC, blur: blur}}
    - {id: practice-SL, file: practice-SL.mp4, make: {model: blink, profile: SL, duration_frames: 11, character: photoreal, exemplar: 6, amplitude: FC, blur: blur}}
  pairs: [[practice-model, practice-SL]]
calibration:
  # as blink-profiles: an inter-ocular distance of 6 cm (6 / 0.44 of the clip's width)
  clip_width_cm: 13.64
clips:
  dir: ../stimuli/clips/blink-profiles-2afc
  fps: 30
  width: 320
  height: 240
