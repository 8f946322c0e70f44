# Fixed-pair choice trials for the participant page's tests: two pairs compared on profile,
# each shown in both orders (four trials), played one after the other.
slug: choice-page
title: Choice page test
consent: Test consent for the choice page test.
instructions: Watch both clips, then choose the one that looked more natural.
trial: choice
choice:
  question: Which blink looked more natural?
  presentation: sequential
  gap_ms: 300
pairs: {compare: profile, counterbalance: true}
factors:
  - {name: profile, levels: [model, linear]}
stimuli:
  - {id: c-model-1, file: c-model-1.mp4, levels: {profile: model}}
  - {id: c-model-2, file: c-model-2.mp4, levels: {profile: model}}
  - {id: c-linear-1, file: c-linear-1.mp4, levels: {profile: linear}}
  - {id: c-linear-2, file: c-linear-2.mp4, levels: {profile: linear}}
clips: {dir: clips/choice-page}
