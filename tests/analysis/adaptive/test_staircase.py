"""Transformed up-down staircases: mechanics worked by hand, and convergence (Levitt 1971)."""

import numpy as np
import pytest
from perceptlab.analysis.adaptive.observers import simulate_observer
from perceptlab.analysis.adaptive.staircase import Staircase, track_reversals

GRID = list(range(0, 21))


def run(stair: Staircase, answers) -> Staircase:
    for yes in answers:
        stair.update(yes)
    return stair


def test_one_up_two_down_by_hand():
    s = run(Staircase(GRID, start=10, down=2, steps=(2, 1)), [1, 1, 1, 0, 0, 1, 1])
    # 10 y, 10 y -> down 2 (first step: no reversal) -> 8; 8 y, 8 n -> up: reversal at 8,
    # step now steps[1] = 1 -> 9; 9 n -> up (same direction) -> 10; 10 y, 10 y -> down:
    # reversal at 10 -> 9
    assert [x for x, _ in s.trials] == [10, 10, 8, 8, 9, 10, 10]
    assert s.reversals == [8, 10] and s.value == 9
    # a single yes does not move a 1-up-2-down track; a no after it does (the run restarts)
    assert run(s, [1]).value == 9 and run(s, [0]).value == 10 and s.reversals == [8, 10, 9]


def test_one_up_one_down_and_two_up_one_down():
    s = run(Staircase(GRID, start=5), [1, 1, 0, 1, 0, 0])
    # 5 y -> 4 y -> 3 n -> 4 (rev 3) y -> 3 (rev 4) n -> 4 (rev 3) n -> 5
    assert [x for x, _ in s.trials] == [5, 4, 3, 4, 3, 4]
    assert s.reversals == [3, 4, 3] and s.value == 5
    s = run(Staircase(GRID, start=5, up=2), [0, 1, 0, 0, 1])
    # 5 n (one no: no move), 5 y -> down to 4 (and the no run broken); 4 n, 4 n -> up:
    # reversal at 4 -> 5; 5 y -> down: reversal at 5 -> 4
    assert [x for x, _ in s.trials] == [5, 5, 4, 4, 5]
    assert s.reversals == [4, 5] and s.value == 4


def test_step_after_each_reversal_the_last_repeating():
    s = Staircase(GRID, start=10, steps=(4, 2, 1))
    moves = []
    for yes in [1, 0, 1, 0, 1, 0, 1]:  # alternating: every answer after the first reverses
        before = s.value
        s.update(yes)
        moves.append(s.value - before)
    # first step 4 (0 reversals); then reversal 1 -> 2, reversal 2 -> 1, and 1 thereafter
    assert moves == [-4, 2, -1, 1, -1, 1, -1]
    assert s.reversals == [6, 8, 7, 8, 7, 8]


def test_reversals_are_direction_changes_only():
    s = run(Staircase(GRID, start=10), [1, 1, 1, 0, 0, 0, 1])
    # 10 -> 9 -> 8 -> 7, up at 7 (reversal) -> 8 -> 9 -> 10, down at 10 (reversal) -> 9
    assert s.reversals == [7, 10] and s.value == 9
    assert track_reversals([x for x, _ in s.trials] + [s.value]) == s.reversals


def test_stop_rules_whichever_first():
    s = run(Staircase(GRID, start=10, stop_reversals=2, stop_trials=50), [1, 0, 1])
    assert s.stopped and s.value is None and len(s.reversals) == 2 and s.candidates == ()
    with pytest.raises(ValueError, match="stopped"):
        s.update(True)
    s = run(Staircase(GRID, start=10, stop_reversals=20, stop_trials=3), [1, 1, 1])
    assert s.stopped and s.value is None and s.reversals == []
    assert not Staircase(GRID, start=10).stopped  # no rule: runs until told otherwise


def test_grid_snapping_and_clamping():
    grid = [7, 7.5, 8, 9, 10, 12]
    s = Staircase(grid, start=9.4, steps=(1.3,))
    assert s.value == 9  # start snapped
    s.update(True)  # 9 - 1.3 = 7.7: nearest 7.5
    assert s.value == 7.5
    s.update(False)  # 7.5 + 1.3 = 8.8: nearest 9
    assert s.value == 9
    fine = Staircase([1, 2, 3], start=2, steps=(0.2,))
    fine.update(True)  # 1.8 snaps back to 2: a step below the grid's resolution moves one value
    assert fine.value == 1
    fine.update(True)  # clamped at the bottom end; still a step down
    assert fine.value == 1 and fine.reversals == []
    fine.update(False)  # up: a direction change at the end is a reversal
    assert fine.value == 2 and fine.reversals == [1]
    tie = Staircase([0, 1, 2, 3], start=1.5)
    assert tie.value == 1  # a tie snaps to the lower value
    top = Staircase([0, 1, 2], start=99)
    assert top.value == 2


def test_candidates_are_the_values_after_each_answer():
    s = Staircase(GRID, start=10, down=2, steps=(2, 1), stop_reversals=3)
    for yes in [1, 1, 1, 0, 0, 1, 1, 1]:
        expected = set()
        for answer in (True, False):
            twin = Staircase.from_history([y for _, y in s.trials] + [answer], **s_params())
            if twin.value is not None:
                expected.add(twin.value)
        assert s.candidates == tuple(sorted(expected))
        assert [s.after(True), s.after(False)] == [
            Staircase.from_history([y for _, y in s.trials] + [a], **s_params()).value
            for a in (True, False)
        ]
        s.update(yes)
    assert len(s.trials) == 8  # the candidates left the state alone


def s_params() -> dict:
    return dict(grid=GRID, start=10, down=2, steps=(2, 1), stop_reversals=3)


def test_rebuilding_from_history_gives_the_same_next_value():
    params = dict(grid=np.round(np.arange(7, 13.01, 0.5), 2), start=12, down=2, steps=[1, 0.5])
    stair = Staircase(**params, stop_trials=40)
    history = simulate_observer(stair, threshold=9.3, slope=2.0, rng=7)
    for cut in (0, 1, 5, 17, 39):
        live = Staircase(**params, stop_trials=40)
        for _, yes in history[:cut]:
            live.update(yes)
        rebuilt = Staircase.from_history(history[:cut], **params, stop_trials=40)
        again = Staircase.from_history([y for _, y in history[:cut]], **params, stop_trials=40)
        assert rebuilt.value == live.value == again.value == history[cut][0]
        assert rebuilt.candidates == live.candidates and rebuilt.reversals == live.reversals
    assert Staircase.from_history(history, **params, stop_trials=40).stopped
    with pytest.raises(ValueError, match="trial 1: x = 11.5 was presented"):
        Staircase.from_history([(12, True), (11.5, True)], **params)


def test_estimate_is_the_mean_of_the_last_reversals():
    s = run(Staircase(GRID, start=5), [1, 1, 0, 1, 0, 0])
    assert s.reversals == [3, 4, 3]
    assert s.estimate() == pytest.approx(10 / 3)
    assert s.estimate(last=2) == 3.5 and s.estimate(last=0) is None
    assert Staircase(GRID, start=5).estimate() is None


def test_bad_parameters_say_what_is_wrong():
    with pytest.raises(ValueError, match="grid"):
        Staircase([], start=1)
    with pytest.raises(ValueError, match="up .* and down"):
        Staircase(GRID, start=1, down=0)
    with pytest.raises(ValueError, match="steps"):
        Staircase(GRID, start=1, steps=(1, -1))
    with pytest.raises(ValueError, match="stop_trials"):
        Staircase(GRID, start=1, stop_trials=0)


@pytest.mark.parametrize("down", [1, 2, 3])
def test_converges_to_the_levitt_target(down):
    # Levitt (1971): an up = 1, down = d track converges to P(yes) = 0.5 ** (1 / d): 50 %,
    # 70.7 %, 79.4 %. For the logistic observer (threshold 10, slope 1) that is
    # x = 10 + logit(0.5 ** (1 / d)): 10, 10.881, 11.347.
    target = 0.5 ** (1 / down)
    expected = 10 + np.log(target / (1 - target))
    grid = np.round(np.arange(0, 20.001, 0.1), 10)
    estimates = []
    for seed in range(200):
        stair = Staircase(grid, start=14, down=down, steps=[2, 1, 0.5, 0.25], stop_reversals=24)
        simulate_observer(stair, threshold=10, slope=1, rng=seed)
        estimates.append(stair.estimate(last=16))
    mean, se = np.mean(estimates), np.std(estimates, ddof=1) / np.sqrt(len(estimates))
    # 3 SE of the mean over the 200 runs, plus 0.05 (5 % of the function's scale, 1 / slope)
    # for the small bias of reversal means with a finite step (Garcia-Perez 1998, Vision Res.
    # 38, 1861-1881)
    assert abs(mean - expected) < 3 * se + 0.05
    if down > 1:  # and clearly not the 50 % point
        assert mean - 10 > 0.5
