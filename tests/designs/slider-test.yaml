# A small genuineness design for the tests: a slider answered with the arrow keys and Enter.
slug: slider-test
title: Slider test
consent: "Test consent with <b>HTML</b> that must show as text."
instructions: Rate each clip.
scale:
  type: slider
  min: 0
  max: 100
  labels: [not genuine, genuine]
playback:
  replays: true
  max_plays: 3
factors:
  - name: smile_type
    levels: [posed, spontaneous]
  - name: group
    levels: [a, b]
    type: between
stimuli:
  - {id: posed-a, file: posed-a.mp4, levels: {smile_type: posed, group: a}}
  - {id: spont-a, file: spont-a.mp4, levels: {smile_type: spontaneous, group: a}}
  - {id: posed-b, file: posed-b.mp4, levels: {smile_type: posed, group: b}}
  - {id: spont-b, file: spont-b.mp4, levels: {smile_type: spontaneous, group: b}}
blocks:
  order: random
  repetitions: 2
clips:
  dir: clips/slider-test
