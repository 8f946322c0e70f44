# One pair, shown side by side in both orders (two trials): the page's touch and layout tests.
slug: choice-side
title: Side by side test
consent: Test consent for the side by side test.
instructions: Watch both clips, then choose the one that looked more natural.
trial: choice
choice: {question: "Which one looked more natural?", presentation: side_by_side}
pairs: {list: [[s-model, s-linear]], counterbalance: true}
factors:
  - {name: profile, levels: [model, linear]}
stimuli:
  - {id: s-model, file: s-model.mp4, levels: {profile: model}}
  - {id: s-linear, file: s-linear.mp4, levels: {profile: linear}}
clips: {dir: clips/choice-side}
