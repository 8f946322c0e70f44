# Thesis Ch2 Experiment 2: 5 profile x 4 duration (frames at 30 fps) x 2 character, 5 exemplars, 400 trials.
# Each character's block of 100 clips is shown twice: four blocks, alternating characters.
slug: blink-profiles
title: "Blink naturalness: model blinks against linear and ease-in/ease-out"
description: "Each character's block of 100 clips is shown twice: four blocks, alternating characters."
target_participants: 43
consent: "You will watch short clips of an animated face blinking and rate how natural each blink looks.\nYour ratings are stored with a random id. Press **Enter** if you agree to take part."
instructions: |
  Press **Space** to play each clip. When it has ended, rate how natural the blink
  looked from **1** (very unnatural) to **7** (very natural) with the digit keys.
scale:
  type: likert
  points: 7
  anchors:
    1: very unnatural
    7: very natural
  question: How natural did the blink look?
playback:
  self_initiated: true
  replays: false
factors:
  - name: profile
    levels: [model, SL, AL, SL-ease, AL-ease]
  - name: duration
    levels: ["7", "9", "11", "13"]
  - name: character
    levels: [photoreal, cartoon]
stimuli_file: blink-profiles.csv
blocks:
  by: character
  order: alternate
  repetitions: 2
  shuffle: true
practice:
  # Blinks of the study's kind (Ch2 §2.3: "a brief practice session"), exemplars it does not use
  # (a linear blink's exemplars differ only in onset, frames 8-12: practice-1 starts at 13).
  stimuli:
    - {id: practice-1, file: practice-1.mp4, make: {model: blink, profile: SL, duration_frames: 9, character: photoreal, exemplar: 6, onset_frame: 13}}
    - {id: practice-2, file: practice-2.mp4, make: {model: blink, profile: model, duration_frames: 11, character: cartoon, exemplar: 7}}
calibration:
  # Ch2 §2.3: shown "at actual size, where the inter-ocular distance equals 6 cm"; the blink
  # view's pupils are 0.44 of the clip's width apart (stimuli/face.py), 6 / 0.44 = 13.64 cm.
  clip_width_cm: 13.64
clips:
  dir: ../stimuli/clips/blink-profiles
  fps: 30
  width: 320
  height: 240
analysis:
  dv: response
  within: [profile, duration, character]
  # Ch2 §2.3.2: all pairwise comparisons of profile, and of duration (7 vs 9 not significant).
  posthoc: [profile, duration]
  adjust: bonferroni
