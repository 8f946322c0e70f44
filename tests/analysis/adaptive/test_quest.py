"""QUEST+ (Watson 2017): selection by expected entropy, posterior updates, stops, replay."""

import numpy as np
import pytest
from perceptlab.analysis.adaptive.observers import simulate_observer
from perceptlab.analysis.adaptive.psychometric import psychometric
from perceptlab.analysis.adaptive.quest import QuestPlus

GRID = np.round(np.arange(6, 14.01, 0.5), 4)
PARAMS = dict(grid=GRID, thresholds=np.arange(7, 13.01, 0.25), slopes=[0.5, 1, 1.5, 2, 3, 4])


def brute_force_next(grid, thresholds, slopes, history, guess=0.0, lapse=0.0) -> float:
    """Watson (2017) eq. 5-8 written out term by term: the x of least expected entropy."""
    t, s = np.meshgrid(thresholds, slopes, indexing="ij")
    post = np.ones(t.shape)
    for x, yes in history:
        p = psychometric(x, t, s, guess=guess, lapse=lapse)
        post *= p if yes else 1 - p
    post /= post.sum()
    best, best_x = np.inf, None
    for x in grid:
        p_yes = psychometric(x, t, s, guess=guess, lapse=lapse)
        expected = 0.0
        for like in (p_yes, 1 - p_yes):
            joint = post * like
            marginal = joint.sum()
            q = joint[joint > 0] / marginal
            expected += marginal * -(q * np.log(q)).sum()
        if expected < best - 1e-9:
            best, best_x = expected, float(x)
    return best_x


def test_selection_is_the_minimum_expected_entropy():
    rng = np.random.default_rng(5)
    q = QuestPlus(**PARAMS, guess=0.5, lapse=0.02)
    history = []
    for _ in range(12):
        assert q.value == brute_force_next(
            GRID, PARAMS["thresholds"], PARAMS["slopes"], history, 0.5, 0.02
        )
        yes = bool(rng.random() < 0.7)
        history.append((q.value, yes))
        q.update(q.value, yes)


def test_ties_go_to_the_lowest_x():
    # a prior symmetric about 10 and x = 9, 11 symmetric about it: equal expected entropies
    q = QuestPlus(grid=[9, 11], thresholds=[8, 10, 12], slopes=[1])
    assert q.value == 9
    q = QuestPlus(grid=[11, 9], thresholds=[12, 10, 8], slopes=[1])  # order of input is moot
    assert q.value == 9


def test_posterior_update_and_estimate():
    q = QuestPlus(grid=[9, 10, 11], thresholds=[9, 10, 11], slopes=[1, 2])
    q.update(10, True)
    # posterior ∝ P(yes | x = 10, t, s), uniform prior; the mean worked out directly
    t, s = np.meshgrid([9, 10, 11], [1, 2], indexing="ij")
    w = psychometric(10, t, s)
    w /= w.sum()
    est = q.estimate()
    assert est["threshold"] == pytest.approx((w * t).sum())
    assert est["slope"] == pytest.approx((w * s).sum())
    assert est["threshold_sd"] == pytest.approx(np.sqrt((w * (t - (w * t).sum()) ** 2).sum()))
    assert set(est) == {"threshold", "threshold_sd", "slope", "slope_sd"}


def test_an_x_off_the_grid_is_used_as_presented():
    on = QuestPlus(**{**PARAMS, "grid": np.append(GRID, 9.3)})
    off = QuestPlus(**PARAMS)
    for quest in (on, off):
        quest.update(9.3, False)
    assert on.estimate() == off.estimate()


def test_candidates_are_the_values_after_a_yes_and_after_a_no():
    q = QuestPlus(**PARAMS, stop_trials=30)
    rng = np.random.default_rng(2)
    for _ in range(10):
        after = {}
        for yes in (True, False):
            twin = QuestPlus.from_history(q.trials + [(q.value, yes)], **PARAMS, stop_trials=30)
            after[yes] = twin.value
        assert (q.after(True), q.after(False)) == (after[True], after[False])
        assert q.candidates == tuple(sorted(set(after.values())))
        before = q.estimate()
        q.candidates  # noqa: B018 (computing them leaves the state alone)
        assert q.estimate() == before
        q.update(q.value, bool(rng.random() < 0.5))


def test_stops_by_trials_and_by_posterior_sd():
    q = QuestPlus(**PARAMS, stop_trials=5)
    simulate_observer(q, threshold=10, slope=2, rng=1)
    assert len(q.trials) == 5 and q.stopped and q.value is None and q.candidates == ()
    with pytest.raises(ValueError, match="stopped"):
        q.update(10, True)
    q = QuestPlus(**PARAMS, stop_sd=0.4)
    history = simulate_observer(q, threshold=10, slope=2, rng=1)
    assert q.estimate()["threshold_sd"] <= 0.4 and q.value is None
    shorter = QuestPlus.from_history(history[:-1], **PARAMS, stop_sd=0.4)
    assert shorter.estimate()["threshold_sd"] > 0.4 and shorter.value == history[-1][0]
    # the candidates know when a branch would stop
    assert None not in shorter.candidates and len(shorter.candidates) <= 1


def test_rebuilding_from_history_gives_the_same_next_value():
    live = QuestPlus(**PARAMS, lapse=0.02, stop_trials=40)
    history = simulate_observer(live, threshold=9.4, slope=1.5, lapse=0.02, rng=11)
    for cut in (0, 1, 7, 25, 39):
        rebuilt = QuestPlus.from_history(history[:cut], **PARAMS, lapse=0.02, stop_trials=40)
        again = QuestPlus.from_history(history[:cut], **PARAMS, lapse=0.02, stop_trials=40)
        assert rebuilt.value == again.value == history[cut][0]
        assert rebuilt.candidates == again.candidates and rebuilt.estimate() == again.estimate()
    assert QuestPlus.from_history(history, **PARAMS, lapse=0.02, stop_trials=40).stopped


def test_posterior_mean_within_its_interval_of_the_true_threshold():
    # 40 simulated observers (logistic, threshold 10.2, slope 1.5, both on the prior's grid),
    # 40 trials each: the 95 % posterior interval (mean +- 1.96 SD) should hold the truth
    # for about 95 % of them. With 40 observers, if the coverage were 95 % the number
    # holding it falls below 34 (85 %) with probability 0.0034 (R: pbinom(33, 40, 0.95)).
    hits = 0
    for seed in range(40):
        q = QuestPlus(**PARAMS, stop_trials=40)
        simulate_observer(q, threshold=10.25, slope=1.5, rng=seed)
        est = q.estimate()
        hits += abs(est["threshold"] - 10.25) <= 1.96 * est["threshold_sd"]
    assert hits >= 34


def test_lapse_as_a_third_parameter_and_weibull():
    q = QuestPlus(**PARAMS, lapses=[0.0, 0.02, 0.05, 0.1], stop_trials=60)
    simulate_observer(q, threshold=10, slope=2, lapse=0.1, rng=4)
    est = q.estimate()
    assert {"lapse", "lapse_sd"} <= set(est) and 0 <= est["lapse"] <= 0.1
    assert abs(est["threshold"] - 10) <= 2 * est["threshold_sd"] + 0.25
    w = QuestPlus(grid=[1, 2, 3, 4, 5], thresholds=[2, 3, 4], slopes=[2, 4], function="weibull")
    w.update(3, True)
    assert w.estimate()["threshold"] < 3  # a yes at 3 favours the lower thresholds


def test_bad_parameters_say_what_is_wrong():
    with pytest.raises(ValueError, match="function must be"):
        QuestPlus(**PARAMS, function="cauchy")
    with pytest.raises(ValueError, match="slopes must be > 0"):
        QuestPlus(grid=GRID, thresholds=[10], slopes=[0, 1])
    with pytest.raises(ValueError, match="thresholds must hold"):
        QuestPlus(grid=GRID, thresholds=[], slopes=[1])
    with pytest.raises(ValueError, match="weibull"):
        QuestPlus(grid=[0, 1], thresholds=[1], slopes=[1], function="weibull")
    with pytest.raises(ValueError, match="guess"):
        QuestPlus(**PARAMS, guess=0.5, lapse=0.5)
    with pytest.raises(ValueError, match="likelihood table .* 20000000 entries"):
        QuestPlus(grid=range(2000), thresholds=range(2000), slopes=range(1, 6))


def test_an_answer_the_function_calls_impossible_is_taken_as_a_lapse():
    # P(yes | x = -800) is 0 to double precision with lapse 0: the answer must still be taken
    # (a participant's answer is never refused); equally impossible under both thresholds, it
    # leaves the uniform posterior as it was (mean (1 + 5) / 2).
    quest = QuestPlus(grid=[1, 2], thresholds=[1, 5], slopes=[1], guess=0.0)
    quest.update(-800, True)
    assert quest.estimate()["threshold"] == pytest.approx(3.0)
    steep = QuestPlus(grid=[0, 40], thresholds=[1, 2], slopes=[100], lapse=0.0)
    steep.update(40, False)  # P(yes | 40) = 1 - 1e-1700 under both thresholds
    assert steep.value in (0.0, 40.0)
