# A three-trial study recruited through a mturk-style panel, for the recruitment tests.
slug: mturk-test
title: Panel test (mturk)
description: Rate three short clips.
recruitment: mturk
completion_code: C0MPL3TE
consent: Test consent.
instructions: Rate each clip.
scale: {type: likert, points: 7}
factors:
  - {name: profile, levels: [model, linear, ease]}
stimuli:
  - {id: s-model, file: s-model.mp4, levels: {profile: model}}
  - {id: s-linear, file: s-linear.mp4, levels: {profile: linear}}
  - {id: s-ease, file: s-ease.mp4, levels: {profile: ease}}
clips: {dir: clips/mturk-test}
