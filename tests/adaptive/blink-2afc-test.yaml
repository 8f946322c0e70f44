# A small adaptive choice design for the participant page's tests: the blink duration judged most
# natural, by two interleaved 1-up-1-down staircases (from short and from long) over real blink
# clips at the demo's size, rendered on demand. Kept out of tests/designs: its clips are never
# built ahead (that is what rendering on demand is for).
slug: blink-2afc-test
title: Blink duration test
consent: Test consent for the blink duration test.
instructions: Watch both clips, then choose the blink that looked more natural.
trial: choice
choice:
  question: Which blink looked more natural?
  presentation: sequential
  gap_ms: 300
adaptive:
  interleave: cycle
  procedures:
    - &staircase
      name: from-short
      method: staircase
      parameter: duration_frames
      grid: {from: 8, to: 12, step: 0.5}
      alternatives:
        - {name: shorter, offset: -1, make: &make {model: blink, profile: model, character: photoreal, exemplar: 3}}
        - {name: longer, offset: 1, make: *make}
      yes_when: shorter
      start: 8
      steps: [1, 0.5]
      stop: {trials: 5}
    - <<: *staircase
      name: from-long
      start: 12
clips: {dir: clips/blink-2afc-test, fps: 30, width: 320, height: 240}
