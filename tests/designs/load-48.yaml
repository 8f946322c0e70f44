# The load and fault tests' design: 48 slider trials from 4 clips (4 stimuli x 12 repetitions),
# the size of the thesis's smile-linearity experiments with few clips to build.
slug: load-48
title: Load test
consent: "Load test consent."
instructions: Rate each clip.
scale:
  type: slider
  min: 0
  max: 100
  labels: [not genuine, genuine]
factors:
  - name: smile_type
    levels: [posed, spontaneous, model, ease]
stimuli:
  - {id: posed, file: posed.mp4, levels: {smile_type: posed}}
  - {id: spontaneous, file: spontaneous.mp4, levels: {smile_type: spontaneous}}
  - {id: model, file: model.mp4, levels: {smile_type: model}}
  - {id: ease, file: ease.mp4, levels: {smile_type: ease}}
blocks:
  order: random
  repetitions: 12
clips:
  dir: clips/load-48
