# A Prolific design with one place and quality rules: a held-back session takes no place.
slug: quality-quota
title: Quality rules and a quota (prolific)
recruitment: prolific
completion_code: QU0TA1
scale: {type: likert, points: 7}
factors:
  - {name: profile, levels: [model, linear]}
stimuli:
  - {id: qm, file: qm.mp4, levels: {profile: model}}
  - {id: ql, file: ql.mp4, levels: {profile: linear}}
clips: {dir: clips/quality-quota, width: 64, height: 48}
assignment: {quota: 1}
quality: {straight_lining: 2}
