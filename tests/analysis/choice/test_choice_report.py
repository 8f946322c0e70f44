"""The choice report renders for pair trials, adaptive trials and both, with real PNG figures
whose table values are the library's."""

import html
import re

import numpy as np
import pandas as pd
import pytest
from helpers.paths import TESTS
from perceptlab.analysis import bradley_terry, choice_figures, choice_report, pair_proportions
from perceptlab.analysis.report._pieces import _cell

FIXTURES = TESTS / "fixtures"
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
GRID = np.arange(8.0, 12.01, 0.5)


def simulate_staircases(participants: int = 5, seed: int = 16) -> pd.DataFrame:
    """Export rows of the demo's design: per profile a 1-up-1-down staircase from below and
    one from above over the blink duration x (alternatives x - 1 and x + 1), interleaved at
    random; yes = "chose the shorter", P(yes | x) = logistic(2 (x - natural duration))."""
    rng = np.random.default_rng(seed)
    rows = []
    for p in range(1, participants + 1):
        natural = {"model": 10.0 + rng.normal(0, 0.4), "SL": 9.4 + rng.normal(0, 0.4)}
        runs = []
        for profile in ("model", "SL"):
            for name, start in (("up", 8.0), ("down", 12.0)):
                x, last, reversals, track = start, None, 0, []
                while len(track) < 14 and reversals < 6:
                    yes = rng.random() < 1 / (1 + np.exp(-2 * (x - natural[profile])))
                    track.append((f"{profile}-{name}", profile, x, int(yes)))
                    direction = -1 if yes else 1
                    if last is not None and direction != last:
                        reversals += 1
                    last = direction
                    step = (1.0, 0.5)[min(reversals, 1)]
                    x = float(np.clip(x + direction * step, GRID[0], GRID[-1]))
                runs.append(track)
        order = rng.permutation(np.repeat(np.arange(len(runs)), [len(r) for r in runs]))
        cursor = [0] * len(runs)
        for trial, r in enumerate(order, start=1):
            procedure, profile, x, yes = runs[r][cursor[r]]
            cursor[r] += 1
            first_shorter = rng.random() < 0.5
            chosen, unchosen = ("shorter", "longer") if yes else ("longer", "shorter")
            first = "shorter" if first_shorter else "longer"
            rows.append({
                "participant": f"p{p:02d}", "trial": trial, "trial_type": "choice",
                "first": first, "second": "longer" if first_shorter else "shorter",
                "chosen": chosen, "unchosen": unchosen, "order": "ab" if first_shorter else "ba",
                "response": 1 if chosen == first else 2, "procedure": procedure, "x": x,
                "yes": yes, "profile": profile,
            })  # fmt: skip
    return pd.DataFrame(rows)


def stand_in_estimates(adaptive: pd.DataFrame, group: str | None = None) -> pd.DataFrame:
    """A simple stand-in with threshold_estimates' columns (mean x of each track's second
    half, its range as the interval), for the report's layout only: no statistics tested."""
    key = group or "procedure"
    out = []
    for (person, level), rows in adaptive.groupby(["participant", key]):
        x = rows.sort_values("trial")["x"].to_numpy()[len(rows) // 2 :]
        out.append({"participant": person, key: level, "n_trials": len(rows),
                    "threshold": x.mean(), "threshold_ci_low": x.min(),
                    "threshold_ci_high": x.max(), "slope": np.nan, "slope_ci_low": np.nan,
                    "slope_ci_high": np.nan, "reversals_mean": np.nan})  # fmt: skip
    frame = pd.DataFrame(out)
    pooled = frame.groupby(key, as_index=False)["threshold"].mean()
    pooled = pooled.assign(participant="pooled", n_trials=len(adaptive))
    pooled["threshold_ci_low"] = pooled["threshold"] - 0.3
    pooled["threshold_ci_high"] = pooled["threshold"] + 0.3
    return pd.concat([frame, pooled], ignore_index=True)


@pytest.fixture(scope="module")
def pairs() -> pd.DataFrame:
    return pd.read_csv(FIXTURES / "choice_trials.csv")  # from tests/r/make_choice_fixtures.R


@pytest.fixture(scope="module")
def adaptive() -> pd.DataFrame:
    return simulate_staircases()


def _assert_png(png: bytes) -> None:
    assert png[:8] == PNG_SIGNATURE
    width, height = int.from_bytes(png[16:20], "big"), int.from_bytes(png[20:24], "big")
    assert 250 < width < 2000 and 150 < height < 2500, (width, height)
    assert len(png) > 5_000  # something is drawn


def _inline_pngs(page: str) -> list[bytes]:
    import base64

    return [
        base64.b64decode(s) for s in re.findall(r"data:image/png;base64,([A-Za-z0-9+/=]+)", page)
    ]


def test_pairs_only(pairs):
    page = choice_report(pairs, title="Pairs <pilot>", factors=["profile", "duration"])
    assert "Pairs &lt;pilot&gt;" in page and "<pilot>" not in page  # escaped
    assert "Adaptive procedures" not in page
    for png in _inline_pngs(page):
        _assert_png(png)
    assert len(_inline_pngs(page)) == 2  # scale values of the stimuli and of the levels
    table = pair_proportions(pairs)
    row = table.iloc[2]  # SL-11 vs model-9
    assert f"<td>{row['pair']}</td>" in page
    assert f"<td>{_cell(float(row['p_adj']))}</td>" in page
    scale = bradley_terry(pairs)
    assert f"<td>{_cell(float(scale.loc[3, 'scale']))}</td>" in page  # model-9: 0.9122
    assert "<td>0.9122</td>" in page  # glm coefficient, tests/fixtures/choice_fixtures.json
    assert "70 of 144" in page  # order bias: binom.test(70, 144)
    assert "pooled over participants" in page
    assert "<td>9</td>" in page and "<td>9.0000</td>" not in page  # a level, not a number
    # profile levels by duration: glm scale and SE at duration 9, choice_fixtures.json
    assert "levels of the compared factor, by duration" in page
    assert "<td>0.3365</td><td>0.4140</td>" in page


def test_adaptive_only(adaptive):
    estimates = stand_in_estimates(adaptive, "profile")
    page = choice_report(
        adaptive, title="Most natural blink", group="profile", estimates=estimates,
        parameter="duration_frames", x_range=(7, 13), summary="Demo.",
    )  # fmt: skip
    assert "Pairs</h2>" not in page and "Bradley-Terry" not in page
    assert "Adaptive procedures: thresholds" in page
    pngs = _inline_pngs(page)
    assert len(pngs) == 2
    for png in pngs:
        _assert_png(png)
    pooled = estimates[(estimates.participant == "pooled") & (estimates.profile == "model")]
    assert f"<td>{_cell(float(pooled['threshold'].iloc[0]))}</td>" in page
    assert "order-bias" in page  # adaptive choices have an order too


@pytest.mark.slow
def test_both_and_the_figures(pairs, adaptive, tmp_path):
    both = pd.concat([pairs, adaptive], ignore_index=True)
    estimates = stand_in_estimates(adaptive, "profile")
    options = dict(group="profile", estimates=estimates, parameter="duration_frames",
                   x_range=(7, 13))  # fmt: skip
    page = choice_report(both, title="Both", **options)
    assert "Pairs</h2>" in page and "Adaptive procedures" in page
    assert f"{len(pairs)} pair trial(s) and {len(adaptive)} adaptive trial(s)" in page
    figures = choice_figures(both, **options)
    assert set(figures) == {"bradley_terry", "bradley_terry_levels", "staircases", "thresholds"}
    for name, png in figures.items():
        _assert_png(png)
        (tmp_path / f"{name}.png").write_bytes(png)
    assert sorted(_inline_pngs(page)) == sorted(figures.values())  # the same drawings


@pytest.mark.slow
def test_many_participants_are_cut_and_said(adaptive):
    from perceptlab.analysis.choice._plots import MAX_TRACKS

    many = simulate_staircases(participants=MAX_TRACKS + 2, seed=3)
    figures = choice_report(many, title="Many", estimates=stand_in_estimates(many))
    assert "(2 participant(s) not drawn)" in html.unescape(figures)


def test_no_choice_trials_is_an_error():
    ratings = pd.DataFrame({"participant": ["p1"], "trial_type": ["rating"], "response": [3]})
    with pytest.raises(ValueError, match="no choice trials"):
        choice_report(ratings, title="Ratings")


def test_with_threshold_estimates(adaptive):
    page = choice_report(adaptive, title="Estimated", group="profile", n_boot=50)
    assert "Adaptive procedures: thresholds" in page and "pooled" in page


@pytest.mark.slow
def test_an_estimate_outside_its_percentile_interval_is_drawn(adaptive):
    # A percentile bootstrap interval need not hold its estimate (an estimate at a bound of the
    # fit, resamples falling on one side): the forest plot must still be drawn, not refused
    # with matplotlib's "'xerr' must not contain negative values".
    estimates = stand_in_estimates(adaptive, "profile")
    first = estimates.index[0]
    estimates.loc[first, "threshold_ci_low"] = estimates.loc[first, "threshold"] + 0.5
    estimates.loc[first, "threshold_ci_high"] = estimates.loc[first, "threshold"] + 1.0
    page = choice_report(adaptive, title="Outside", group="profile", estimates=estimates)
    assert len(_inline_pngs(page)) == 2
