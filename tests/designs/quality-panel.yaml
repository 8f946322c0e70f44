# A Prolific design whose quality rules hold junk sessions back from the completion code.
slug: quality-panel
title: Quality rules (prolific)
recruitment: prolific
completion_code: QU4L1TY
scale: {type: likert, points: 7}
factors:
  - {name: profile, levels: [model, linear]}
stimuli:
  - {id: m1, file: m1.mp4, levels: {profile: model}}
  - {id: m2, file: m2.mp4, levels: {profile: model}}
  - {id: l1, file: l1.mp4, levels: {profile: linear}}
  - {id: l2, file: l2.mp4, levels: {profile: linear}}
catch_trials:
  - {id: press-one, file: press-one.mp4, answer: 1}
clips: {dir: clips/quality-panel, width: 64, height: 48}
quality:
  min_response_ms: 300
  straight_lining: 4
  fast_rt_ms: 150
  max_fast_share: 0.5
  max_failed_catch: 0
