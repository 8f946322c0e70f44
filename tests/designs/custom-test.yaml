# A study on a panel of one's own: its parameter names and completion URL template.
slug: custom-test
title: Panel test (custom)
recruitment: custom
custom_panel:
  id_param: pid
  params: [wave]
  completion_url: "https://panel.example/done?code={code}&pid={pid}&wave={wave}"
completion_code: CUST0M
consent: Test consent.
scale: {type: likert, points: 7}
factors:
  - {name: profile, levels: [model, linear]}
stimuli:
  - {id: u-model, file: u-model.mp4, levels: {profile: model}}
  - {id: u-linear, file: u-linear.mp4, levels: {profile: linear}}
clips: {dir: clips/custom-test}
