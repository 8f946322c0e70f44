# Clips shown at a physical size after a credit-card calibration, for the calibration test.
slug: calibration-test
title: Calibration test
consent: Test consent.
scale: {type: likert, points: 7}
factors:
  - {name: profile, levels: [model, linear]}
stimuli:
  - {id: c-model, file: c-model.mp4, levels: {profile: model}}
  - {id: c-linear, file: c-linear.mp4, levels: {profile: linear}}
calibration: {clip_width_cm: 10}
clips: {dir: clips/calibration-test}
