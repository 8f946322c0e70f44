# Fixed-pair choice trials (2AFC): model against linear blinks, each pair in both orders.
slug: choice-test
title: Choice test
consent: Test consent.
instructions: Choose the blink that looked more natural.
trial: choice
choice: {question: "Which blink looked more natural?", presentation: sequential, gap_ms: 300}
pairs: {compare: profile, counterbalance: true}
factors:
  - {name: profile, levels: [model, SL]}
  - {name: duration, levels: ["9", "13"]}
stimuli:
  - {id: model-9, file: model-9.mp4, levels: {profile: model, duration: "9"}, make: {model: blink, profile: model, duration_frames: 9, exemplar: 1}}
  - {id: SL-9, file: SL-9.mp4, levels: {profile: SL, duration: "9"}, make: {model: blink, profile: SL, duration_frames: 9, exemplar: 1}}
  - {id: model-13, file: model-13.mp4, levels: {profile: model, duration: "13"}, make: {model: blink, profile: model, duration_frames: 13, exemplar: 1}}
  - {id: SL-13, file: SL-13.mp4, levels: {profile: SL, duration: "13"}, make: {model: blink, profile: SL, duration_frames: 13, exemplar: 1}}
practice:
  stimuli:
    - {id: practice-a, file: practice-a.mp4, make: {model: blink, profile: model, duration_frames: 11, exemplar: 2}}
    - {id: practice-b, file: practice-b.mp4, make: {model: blink, profile: AL, duration_frames: 11, exemplar: 2}}
  pairs: [[practice-a, practice-b]]
clips: {dir: clips/choice-test, width: 160, height: 120}
