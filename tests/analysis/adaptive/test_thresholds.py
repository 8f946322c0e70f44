"""Threshold estimates per participant and pooled, with bootstrap CIs, from simulated observers."""

import numpy as np
import pandas as pd
import pytest
from perceptlab.analysis import (
    QuestPlus,
    Staircase,
    fit_psychometric,
    simulate_observer,
    threshold_estimates,
)

TRUE_THRESHOLD, TRUE_SLOPE = 10.0, 1.5
STAIR_GRID = np.round(np.arange(5, 15.01, 0.25), 4)


def staircase(p: int) -> Staircase:
    # 1-up-1-down: converges on the 50 % point, the threshold; started above or below it
    return Staircase(STAIR_GRID, start=13 if p % 2 else 7, steps=[1, 0.5], stop_trials=60)


def quest(p: int) -> QuestPlus:
    return QuestPlus(
        np.round(np.arange(5, 15.01, 0.5), 4),
        np.arange(6, 14.01, 0.25),
        [0.5, 1, 1.5, 2, 3, 4],
        stop_trials=60,
    )


def observers(make, n: int, name: str, seed: int = 1000) -> pd.DataFrame:
    rows = []
    for p in range(n):
        history = simulate_observer(make(p), TRUE_THRESHOLD, TRUE_SLOPE, rng=seed + p)
        rows += [
            {"participant": f"p{p:02d}", "procedure": name, "x": x, "yes": int(y), "trial": i}
            for i, (x, y) in enumerate(history)
        ]
    return pd.DataFrame(rows)


@pytest.fixture(scope="module")
def simulated() -> pd.DataFrame:
    return pd.concat([observers(staircase, 40, "stair"), observers(quest, 40, "quest")])


@pytest.fixture(scope="module")
def estimates(simulated) -> pd.DataFrame:
    return threshold_estimates(simulated, n_boot=200, trial_order="trial")


@pytest.mark.slow
@pytest.mark.parametrize("procedure", ["stair", "quest"])
def test_known_thresholds_are_recovered_within_their_ci(estimates, procedure):
    rows = estimates[(estimates.procedure == procedure) & (estimates.participant != "pooled")]
    assert len(rows) == 40
    covered = (rows.threshold_ci_low <= TRUE_THRESHOLD) & (TRUE_THRESHOLD <= rows.threshold_ci_high)
    # 95 % intervals over 40 observers: if they covered at 95 %, fewer than 34 (85 %) would
    # hold the truth with probability 0.0034 (R: pbinom(33, 40, 0.95)). Percentile intervals
    # from 60 staircase trials cover a little less (0.885 over 200 simulated observers of this
    # design, seeds 1000-1199: the ML slope of few trials is biased upward, Wichmann & Hill
    # 2001a, so the intervals are narrow); then fewer than 34 has probability 0.17
    # (pbinom(33, 40, 0.885)). These seeds give 35 (staircase) and 39 (QUEST+).
    assert covered.sum() >= 34
    slope_covered = (rows.slope_ci_low <= TRUE_SLOPE) & (TRUE_SLOPE <= rows.slope_ci_high)
    assert slope_covered.sum() >= 34
    pooled = estimates[(estimates.procedure == procedure) & (estimates.participant == "pooled")]
    assert len(pooled) == 1
    pooled = pooled.iloc[0]
    assert pooled.threshold_ci_low <= TRUE_THRESHOLD <= pooled.threshold_ci_high
    assert pooled.slope_ci_low <= TRUE_SLOPE <= pooled.slope_ci_high
    assert pooled.n_trials == 40 * 60 and "cluster bootstrap over participants" in pooled.method
    # the pooled interval is far narrower than one participant's
    width = rows.threshold_ci_high - rows.threshold_ci_low
    assert pooled.threshold_ci_high - pooled.threshold_ci_low < width.median() / 3


def test_point_estimates_are_the_ml_fits(simulated, estimates):
    one = simulated[(simulated.participant == "p03") & (simulated.procedure == "stair")]
    row = estimates[(estimates.participant == "p03") & (estimates.procedure == "stair")].iloc[0]
    fit = fit_psychometric(one.x, one.yes)
    assert row.threshold == fit["threshold"] and row.slope == fit["slope"]
    assert row.n_trials == 60 and row.threshold_ci_low < row.threshold < row.threshold_ci_high
    stair = simulated[simulated.procedure == "stair"]
    pooled = estimates[(estimates.participant == "pooled") & (estimates.procedure == "stair")]
    assert pooled.threshold.iloc[0] == fit_psychometric(stair.x, stair.yes)["threshold"]


def test_layout_of_the_table(estimates):
    assert list(estimates.columns) == [
        "participant",
        "procedure",
        "n_trials",
        "threshold",
        "threshold_ci_low",
        "threshold_ci_high",
        "slope",
        "slope_ci_low",
        "slope_ci_high",
        "reversals_mean",
        "at_bound",
        "method",
    ]
    # per procedure (sorted), the participants then the pooled row
    assert list(estimates.procedure.unique()) == ["quest", "stair"]
    assert estimates.participant.tolist()[40] == "pooled"
    assert estimates.method.iloc[0] == (
        "ML logistic fit (guess 0, lapse 0); 95% percentile CI, bootstrap over trials "
        "(200 resamples)"
    )


def test_reversals_mean_is_levitts_estimate_of_each_track(simulated):
    stair = simulated[simulated.procedure == "stair"]
    out = threshold_estimates(stair, n_boot=0, trial_order="trial", reversals=6)
    last_turned = 0
    for p in range(8):
        history = [(r.x, bool(r.yes)) for r in stair[stair.participant == f"p{p:02d}"].itertuples()]
        params = dict(grid=STAIR_GRID, start=13 if p % 2 else 7, steps=[1, 0.5], stop_trials=60)
        replay = Staircase.from_history(history, **params)
        # a reversal made by the last answer is not in the presented values: the data cannot
        # show it (its next value was never presented)
        before = Staircase.from_history(history[:-1], **params)
        if len(replay.reversals) > len(before.reversals):
            last_turned += 1
            replay.reversals.pop()
        row = out[out.participant == f"p{p:02d}"].iloc[0]
        assert row.reversals_mean == pytest.approx(replay.estimate(last=6))
    assert 0 < last_turned < 8  # both cases were checked
    per = out[out.participant != "pooled"].reversals_mean
    assert out[out.participant == "pooled"].reversals_mean.iloc[0] == pytest.approx(per.mean())
    assert threshold_estimates(stair, n_boot=0).reversals_mean.isna().all()  # no trial order
    assert "no bootstrap asked for" in out.method.iloc[0] and out.threshold_ci_low.isna().all()


def test_group_pools_interleaved_procedures():
    # two interleaved staircases per condition (one from above, one from below)
    rows = []
    for p in range(6):
        for profile, shift in (("model", 0.0), ("linear", 1.0)):
            for direction, start in (("down", 13), ("up", 7)):
                stair = Staircase(STAIR_GRID, start=start, steps=[1, 0.5], stop_trials=30)
                history = simulate_observer(stair, 10 + shift, 1.5, rng=[p, start, int(shift)])
                rows += [
                    {
                        "participant": f"p{p}",
                        "procedure": f"{profile}-{direction}",
                        "profile": profile,
                        "x": x,
                        "yes": y,
                        "trial": 2 * i + (direction == "up"),
                    }
                    for i, (x, y) in enumerate(history)
                ]
    data = pd.DataFrame(rows)
    out = threshold_estimates(data, group="profile", n_boot=100, trial_order="trial", reversals=4)
    assert "profile" in out.columns and "procedure" not in out.columns
    assert len(out) == 2 * 7 and set(out.n_trials[out.participant != "pooled"]) == {60}
    one = data[(data.participant == "p2") & (data.profile == "linear")]
    row = out[(out.participant == "p2") & (out.profile == "linear")].iloc[0]
    assert row.threshold == fit_psychometric(one.x, one.yes)["threshold"]
    pooled = out[out.participant == "pooled"].set_index("profile").threshold
    assert pooled["linear"] - pooled["model"] == pytest.approx(1.0, abs=0.4)
    # reversals of both tracks of a condition, the last 4 of each, averaged together
    from perceptlab.analysis import track_reversals

    tracks = [track_reversals(t.sort_values("trial").x) for _, t in one.groupby("procedure")]
    assert row.reversals_mean == pytest.approx(np.mean(tracks[0][-4:] + tracks[1][-4:]))


def test_same_seed_same_table_and_participants_independent(simulated):
    few = simulated[simulated.participant.isin(["p00", "p01", "p02"])]
    a = threshold_estimates(few, n_boot=100, seed=3)
    pd.testing.assert_frame_equal(a, threshold_estimates(few, n_boot=100, seed=3))
    more = threshold_estimates(
        simulated[simulated.participant.isin(["p00", "p01", "p02", "p05"])], n_boot=100, seed=3
    )
    keep = ["participant", "procedure", "threshold_ci_low", "threshold_ci_high"]
    mine = more[more.participant.isin(["p00", "p01", "p02"])][keep].reset_index(drop=True)
    pd.testing.assert_frame_equal(mine, a[a.participant != "pooled"][keep].reset_index(drop=True))
    other = threshold_estimates(few, n_boot=100, seed=4)
    assert not np.allclose(other.threshold_ci_low, a.threshold_ci_low)


def test_participants_without_an_estimate_and_other_rows():
    data = pd.DataFrame(
        {
            "participant": ["a"] * 6 + ["b"] * 6 + ["c"] * 2,
            "procedure": ["s"] * 12 + [None] * 2,  # c's rows: rating trials, not a procedure's
            "x": [8, 9, 10, 11, 9, 10] + [8, 9, 10, 11, 9, 10] + [None, None],
            "yes": [0, 0, 1, 1, 1, 0] + [1] * 6 + [None, None],
        }
    )
    out = threshold_estimates(data, n_boot=50)
    assert out.participant.tolist() == ["a", "b", "pooled"]
    b = out[out.participant == "b"].iloc[0]
    assert np.isnan(b.threshold) and "no estimate: every answer is 'yes'" in b.method
    assert out[out.participant == "a"].threshold.notna().all()
    assert out.iloc[2].n_trials == 12 and np.isfinite(out.iloc[2].threshold)
    single = threshold_estimates(data[data.participant == "a"], n_boot=50)
    assert "no CI: a single participant" in single.iloc[1].method
    with pytest.raises(ValueError, match="no column 'procedure'"):
        threshold_estimates(data.drop(columns="procedure"))
    with pytest.raises(ValueError, match="1/0"):
        threshold_estimates(data.assign(yes=data.yes * 2))
    with pytest.raises(ValueError, match="ci must be"):
        threshold_estimates(data, ci=95)


def test_the_declared_function_is_the_one_fitted(simulated):
    few = simulated[simulated.participant.isin(["p00", "p01"]) & (simulated.procedure == "quest")]
    out = threshold_estimates(few, function="weibull", guess=0.1, lapse=0.02, n_boot=50)
    one = few[few.participant == "p01"]
    fit = fit_psychometric(one.x, one.yes, function="weibull", guess=0.1, lapse=0.02)
    row = out[out.participant == "p01"].iloc[0]
    assert row.threshold == fit["threshold"] and row.slope == fit["slope"]
    assert row.method.startswith("ML weibull fit (guess 0.1, lapse 0.02)")


def test_observer_answers_at_the_rate_of_its_function():
    from perceptlab.analysis import Observer

    bot = Observer(threshold=10, slope=2, guess=0.5, lapse=0.04, rng=9)
    rate = np.mean([bot.answer(10.5) for _ in range(4000)])
    expected = 0.5 + 0.46 / (1 + np.exp(-1))  # guess + (1 - guess - lapse) * logistic(1)
    assert abs(rate - expected) < 3 * np.sqrt(expected * (1 - expected) / 4000)
    a, b = (Observer(10, 2, guess=0.5, lapse=0.04, rng=9) for _ in range(2))
    assert [a.answer(x) for x in range(20)] == [b.answer(x) for x in range(20)]  # a seed replays
    with pytest.raises(ValueError, match="guess"):
        Observer(10, 2, guess=0.7, lapse=0.4)
