# Catch trials and exclusion rules, for the data-quality tests.
slug: quality-test
title: Quality test
scale: {type: likert, points: 7}
factors:
  - {name: profile, levels: [model, linear]}
stimuli:
  - {id: m1, file: m1.mp4, levels: {profile: model}}
  - {id: m2, file: m2.mp4, levels: {profile: model}}
  - {id: l1, file: l1.mp4, levels: {profile: linear}}
  - {id: l2, file: l2.mp4, levels: {profile: linear}}
catch_trials:
  - {id: press-one, file: catch.mp4, answer: 1}
clips: {dir: clips/quality-test}
analysis:
  within: [profile]
  exclusions:
    completed_only: true
    max_failed_catch: 0
    require_played: true
    min_median_rt_ms: 200
    zero_variance: true
    same_device: true
