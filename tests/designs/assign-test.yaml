# A between-participant design with three levels, for the concurrent-assignment test.
slug: assign-test
title: Assignment test
scale: {type: likert, points: 7}
factors:
  - {name: character, levels: [SD, KB, CP], type: between}
stimuli:
  - {id: sd, file: sd.mp4, levels: {character: SD}}
  - {id: kb, file: kb.mp4, levels: {character: KB}}
  - {id: cp, file: cp.mp4, levels: {character: CP}}
assignment: {session_timeout_minutes: 60, quota: 20}
exclude_participants_of: [prolific-test]
clips: {dir: clips/assign-test}
