# The demo of choice trials and adaptive procedures: per participant, the blink duration
# (7 to 13 frames at 30 fps) judged most natural, for the model profile and the linear
# symmetric one (SL). Each trial plays two blinks of one profile, x - 1 and x + 1 frames long;
# "yes" is choosing the shorter, so a 1-up-1-down staircase converges on the x where neither
# is preferred (P(yes) = 0.5): the most natural duration. Two staircases per profile, one
# from short (x = 8) and one from long (x = 12), interleaved at random.
slug: blink-duration-2afc
title: "Blink duration: the most natural length of a model and a linear blink"
description: "2AFC staircases between blinks 2 frames apart, for the model and the SL profile."
target_participants: 20
consent: |
  You will watch pairs of short clips of an animated face blinking, and choose in each pair
  the blink that looked more natural. It takes about 5 minutes.
  Your answers are stored with a random id, nothing else about you. Press **Enter** if you
  agree to take part.
instructions: |
  Each trial plays **two clips, one after the other**, with a short blank between them. The
  same face blinks in both; only the blink differs.

  When both clips have played, choose the blink that looked **more natural**:
  press **1** or **F** for the **first** clip, **2** or **J** for the **second** (on a touch
  screen, tap its button). There is no right answer: go by your impression, and if they look
  alike, choose the one you lean to.

  The trials adapt to your answers, so the session may end before the count shown.
trial: choice
choice:
  question: Which blink looked more natural?
  presentation: sequential
  gap_ms: 600
factors:
  - name: profile
    levels: [model, SL]
adaptive:
  interleave: random
  procedures:
    - &staircase
      name: model-from-short
      method: staircase
      parameter: duration_frames
      grid: {from: 8, to: 12, step: 0.5}
      levels: {profile: model}
      alternatives:
        - {name: shorter, offset: -1, make: &model {model: blink, profile: model, character: photoreal, exemplar: 3}}
        - {name: longer, offset: 1, make: *model}
      yes_when: shorter
      start: 8
      up: 1
      down: 1
      steps: [1, 0.5]
      stop: {reversals: 6, trials: 14}
    - <<: *staircase
      name: model-from-long
      start: 12
    - &linear
      <<: *staircase
      name: SL-from-short
      levels: {profile: SL}
      alternatives:
        - {name: shorter, offset: -1, make: &linear_make {model: blink, profile: SL, character: photoreal, exemplar: 3}}
        - {name: longer, offset: 1, make: *linear_make}
    - <<: *linear
      name: SL-from-long
      start: 12
clips:
  dir: ../stimuli/clips/blink-duration-2afc
  fps: 30
  width: 320
  height: 240
analysis:
  # the report's thresholds and figures per level of these factors (the procedures' levels)
  within: [profile]
simulate:
  # each bot draws its own most natural durations around these (SD participant_sd frames)
  observer:
    threshold: {profile: {model: 9.5, SL: 10.5}}
    slope: 1.2
    lapse: 0.02
    participant_sd: 0.8
