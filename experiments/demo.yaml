# A short blink study to try perceptlab: 2 practice trials, then 18 clips rated for naturalness.
# Build its clips with `perceptlab stimuli build experiments/demo.yaml` (make run does it).
slug: demo
title: How natural is this blink?
description: A demo of a blink naturalness study (3 profiles x 2 durations x 3 exemplars).
target_participants: 10
consent: |
  This is a **demo study**. You will watch 20 short clips of an eye blinking and rate how
  natural each blink looks. It takes about three minutes. Your ratings are stored with a random
  id; nothing else about you is recorded.

  If you agree to take part, choose **I agree** below.
instructions: |
  Each trial shows one short clip of a blink. Play it (you can play each clip once); when it has
  ended, rate how natural the blink looked, from **1** (very unnatural) to **7** (very natural).
  The line below says how, on this device.

  The first two trials are practice.
completion_code: DEMO2026
scale:
  type: likert
  points: 7
  anchors:
    1: very unnatural
    4: neutral
    7: very natural
  question: How natural did the blink look?
playback:
  self_initiated: true
  replays: false
factors:
  - name: profile
    levels: [model, linear, ease]
  - name: duration
    levels: ["9", "13"]
stimuli_file: demo.csv
blocks:
  order: random
  shuffle: true
# The practice clips are none of the rated ones (practice-2 is a duration the study does not rate).
practice:
  stimuli:
    - {id: practice-1, file: practice-1.mp4, make: {model: blink, profile: model, duration_frames: 9, exemplar: 4}}
    - {id: practice-2, file: practice-2.mp4, make: {model: blink, profile: SL, duration_frames: 11, exemplar: 5}}
clips:
  dir: ../stimuli/clips/demo
  fps: 30
  width: 320
  height: 240
analysis:
  dv: response
  within: [profile, duration]
  posthoc: [profile]
  adjust: bonferroni
  # a planned contrast: the model profile against the mean of the other two (weights in the
  # order of profile's levels: model, linear, ease)
  contrasts: ["profile=model vs others:2,-1,-1"]
# How simulated participants rate (perceptlab simulate, perceptlab power): a small advantage
# of the model profile, nothing else.
simulate:
  intercept: 4
  effects: {profile: {model: 0.4, linear: -0.2, ease: -0.2}}
  participant_sd: 0.8
  residual_sd: 1.2
