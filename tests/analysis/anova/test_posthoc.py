"""pairwise() against emmeans (R), scipy/pingouin t-tests and hand-checked properties."""

import json

import numpy as np
import pandas as pd
import pingouin as pg
import pytest
from helpers.paths import TESTS
from perceptlab.analysis.anova.planned import planned_contrasts
from perceptlab.analysis.anova.posthoc import pairwise
from scipy import stats

FIXTURES = TESTS / "fixtures" / "analysis"
DESIGNS = {  # as in tests/r/make_fixtures.R
    "md_12_1": ("rt", "id", ["angle", "noise"], []),
    "obk": ("value", "id", ["phase", "hour"], ["treatment", "gender"]),
    "statsmodels_rm": ("DV", "id", ["A", "B", "D"], []),
    "profiles43": ("response", "participant", ["profile", "duration", "character"], []),
    "characters178": ("response", "participant", ["smile", "sample"], ["character"]),
    "w4b2": ("response", "participant", ["A", "B", "C", "D"], ["grp", "site"]),
    "pingouin_mixed_unbalanced": ("Scores", "Subject", ["Time"], ["Group"]),
    "linearity57": ("response", "participant", ["space", "time", "smile", "character"], []),
    "smile61": ("response", "participant", ["smile", "head"], []),
}


def r_families() -> list:
    return list(_r_families())


def _r_families():
    for name in DESIGNS:
        ref = json.loads((FIXTURES / f"{name}.json").read_text())
        posthoc = pd.DataFrame(ref.get("posthoc") or [])
        if posthoc.empty:
            continue
        for (spec, adjust, model), rows in posthoc.groupby(["spec", "adjust", "model"], sort=False):
            yield pytest.param(
                name, spec, adjust, model, rows, id=f"{name}-{spec}-{adjust}-{model}"
            )


def error_options(model: str) -> dict:
    """pairwise's keywords for a fixture's model ("pooled": the univariate model under the
    pooled error, as the results name it)."""
    return {"model": "univariate", "error": "pooled"} if model == "pooled" else {"model": model}


def test_pooled_model_is_the_deprecated_spelling_of_the_pooled_error():
    data = pd.read_csv(FIXTURES / "smile61.csv")
    args = ("response", "participant", ["smile", "head"], [], "smile:head", "holm")
    pooled = pairwise(data, *args, error="pooled")
    assert pooled.equals(pairwise(data, *args, model="univariate", error="pooled"))
    with pytest.warns(DeprecationWarning, match=r"write model='univariate', error='pooled'"):
        old = pairwise(data, *args, model="pooled")
    assert old.equals(pooled) and set(old["model"]) == {"pooled"}
    with pytest.warns(DeprecationWarning, match="error='pooled'"):
        old = planned_contrasts(data, *args[:4], contrast="smile=poly", model="pooled")
    assert old.equals(planned_contrasts(data, *args[:4], contrast="smile=poly", error="pooled"))
    with pytest.raises(ValueError, match="pooled error is a univariate model"):
        pairwise(data, *args, model="multivariate", error="pooled")
    with pytest.raises(ValueError, match="`model` must be one of"):
        pairwise(data, *args, model="mixed")


def side(text):
    return tuple(text.split(" "))


def aligned(mine: pd.DataFrame, ref: pd.DataFrame) -> pd.DataFrame:
    """Reference rows in ``mine``'s order and orientation (R may order levels differently)."""
    out = []
    for _, row in mine.iterrows():
        left, right = (side(s) for s in row["contrast"].split(" - "))
        for _, r in ref.iterrows():
            by_ok = (pd.isna(r["by"]) and row["by"] is None) or r["by"] == row["by"]
            rl, rr = (side(s) for s in r["contrast"].split(" - "))
            if by_ok and {rl, rr} == {left, right}:
                sign = 1 if rl == left else -1
                low, high = (r.ci_low, r.ci_high) if sign == 1 else (-r.ci_high, -r.ci_low)
                out.append(
                    {
                        "estimate": sign * r.estimate,
                        "se": r.se,
                        "df": r.df,
                        "t": sign * r.t,
                        "p": r.p,
                        "p_adj": r.p_adj,
                        "ci_low": low,
                        "ci_high": high,
                    }
                )
                break
        else:
            raise AssertionError(f"no reference row for {row['by']} {row['contrast']}")
    return pd.DataFrame(out)


@pytest.mark.parametrize("name, spec, adjust, model, ref", r_families())
def test_pairs_match_emmeans(name, spec, adjust, model, ref):
    # expected: emmeans pairs() in tests/fixtures/analysis/<name>.json: on the afex fit with
    # model = "multivariate" or "univariate" (Satterthwaite df across strata), or on
    # aov(y ~ ... + Error(id)) of the cell means for "pooled" (tests/r/make_fixtures.R)
    data = pd.read_csv(FIXTURES / f"{name}.csv")
    dv, subject, within, between = DESIGNS[name]
    options = error_options(model)
    if "|" in spec:
        target, by = spec.split("|")
        effect = f"{target}:{by}"
        mine = pairwise(data, dv, subject, within, between, effect, adjust, target, **options)
    else:
        mine = pairwise(data, dv, subject, within, between, spec, adjust, **options)
    assert set(mine["model"]) == {model}
    assert len(mine) == len(ref)
    expected = aligned(mine, ref)
    for col in ["estimate", "se", "df", "t", "p", "ci_low", "ci_high"]:
        np.testing.assert_allclose(mine[col], expected[col], rtol=1e-6, atol=1e-12, err_msg=col)
    # R's ptukey is not accurate to 1e-6 relative below ~1e-6 (absolute 1e-9 there), nor, with
    # df < 10, below p ~ 1e-3, where it is off by up to 0.3 % (Copenhaver & Holland's
    # quadrature); scipy's value is checked against an independent integral below
    rtol = 5e-3 if adjust == "tukey" and expected["df"].min() < 10 else 1e-6
    np.testing.assert_allclose(mine["p_adj"], expected["p_adj"], rtol=rtol, atol=1e-9)


def studentized_range_sf(x: float, k: int, df: float) -> float:
    """P(q_{k,df} > x) by direct double quadrature of its definition (Tukey 1953)."""
    from scipy import integrate
    from scipy.special import gammaln

    z = np.linspace(-12, 12, 24_001)  # Simpson's rule on a fine grid: the integrand is smooth
    phi = stats.norm.pdf(z)

    def range_sf(s):  # P(range of k standard normals > x s)
        inside = stats.norm.cdf(z + x * s) - stats.norm.cdf(z)
        return integrate.simpson(phi * (1 - k * inside ** (k - 1)), x=z)

    log_c = np.log(df) * df / 2 - gammaln(df / 2) - (df / 2 - 1) * np.log(2)

    def weight(s):  # density of s = sqrt(chi2_df / df)
        return np.exp(log_c + (df - 1) * np.log(s) - df * s * s / 2)

    return integrate.quad(lambda s: weight(s) * range_sf(s), 0, np.inf, epsrel=1e-11, limit=500)[0]


def test_tukey_p_is_the_studentized_range_integral_where_r_is_inexact():
    # md_12_1 cells, multivariate Tukey: df = 9, k = 6 (R's ptukey gives 1.41800e-05 for the
    # last one, 0.23 % off the integral)
    data = pd.read_csv(FIXTURES / "md_12_1.csv")
    mine = pairwise(data, "rt", "id", ["angle", "noise"], [], "angle:noise", "tukey")
    for i in (3, 11):  # two of the 15 pairs
        exact = studentized_range_sf(abs(mine.t[i]) * np.sqrt(2), 6, 9)
        assert mine.p_adj[i] == pytest.approx(exact, rel=1e-8)


def wide_random(seed, n=14, k=4):
    rng = np.random.default_rng(seed)
    y = rng.normal(0, 1, (n, 1)) + rng.normal(0, 1, (n, k)) + np.arange(k) * 0.4
    levels = [f"t{j}" for j in range(k)]
    long = pd.DataFrame(
        [(i, levels[j], y[i, j]) for i in range(n) for j in range(k)],
        columns=["participant", "time", "response"],
    )
    return y, long


def test_no_between_factor_is_the_paired_t_test():
    y, long = wide_random(3)
    res = pairwise(long, within="time", effect="time", adjust="bonferroni")
    for row, (i, j) in zip(
        res.itertuples(), [(0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3)], strict=True
    ):
        ref = stats.ttest_rel(y[:, i], y[:, j])  # scipy's paired t-test
        assert row.t == pytest.approx(ref.statistic, rel=1e-10)
        assert row.p == pytest.approx(ref.pvalue, rel=1e-10)
        assert row.p_adj == pytest.approx(min(1, 6 * ref.pvalue), rel=1e-10)


def test_holm_matches_pingouin_pairwise_tests():
    _, long = wide_random(5)
    mine = pairwise(long, within="time", effect="time", adjust="holm")
    theirs = pg.pairwise_tests(
        long, dv="response", within="time", subject="participant", padjust="holm"
    )
    np.testing.assert_allclose(mine["t"], theirs["T"], rtol=1e-10)
    np.testing.assert_allclose(mine["p_adj"], theirs["p_corr"], rtol=1e-10)


def test_tukey_between_equal_n_matches_pingouin_pairwise_tukey():
    rng = np.random.default_rng(8)
    data = pd.DataFrame(
        {
            "participant": range(30),
            "group": np.repeat(["g1", "g2", "g3"], 10),
            "response": rng.normal(0, 1, 30) + np.repeat([0, 0.5, 1.2], 10),
        }
    )
    data = pd.concat([data.assign(time="t1"), data.assign(time="t2", response=data.response)])
    mine = pairwise(data, within="time", between="group", effect="group", adjust="tukey")
    ref = pg.pairwise_tukey(data[data.time == "t1"], dv="response", between="group")
    np.testing.assert_allclose(mine["estimate"], ref["diff"], rtol=1e-10)
    np.testing.assert_allclose(mine["p_adj"], ref["p_tukey"], rtol=1e-6, atol=1e-12)


def test_marginal_means_weight_cells_equally_not_by_n():
    # between cells of 1 and 9 participants; the EMM of level x averages the two cells
    rows = [(p, "x", "u" if p == 0 else "v", 10.0 if p == 0 else 0.0 + p % 2) for p in range(10)]
    rows += [(p + 10, "y", "u" if p < 5 else "v", 1.0 + p % 2) for p in range(10)]
    frame = pd.DataFrame(rows, columns=["participant", "g", "h", "response"])
    data = pd.concat([frame.assign(w="w1"), frame.assign(w="w2")])
    res = pairwise(data, within="w", between=["g", "h"], effect="g", adjust="bonferroni")
    x_emm = (10.0 + np.mean([p % 2 for p in range(1, 10)])) / 2
    y_emm = (1.4 + 1.6) / 2  # cell means of y/u and y/v
    assert res["estimate"].iloc[0] == pytest.approx(x_emm - y_emm)


def test_simple_effects_are_adjusted_per_family():
    _, long = wide_random(9, k=3)
    data = pd.concat([long.assign(cond="c1"), long.assign(cond="c2", response=long.response * 2)])
    res = pairwise(
        data, within=["time", "cond"], effect="time:cond", adjust="bonferroni", simple="time"
    )
    assert sorted(res["by"].unique()) == ["cond=c1", "cond=c2"]
    assert (res.groupby("by").size() == 3).all()
    np.testing.assert_allclose(res["p_adj"], np.minimum(1, res["p"] * 3))
    both = pairwise(data, within=["time", "cond"], effect="time:cond", simple=True)
    assert set(both["effect"]) == {"time", "cond"}


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"effect": "zz"}, "`effect` factor 'zz'"),
        ({"effect": "time", "adjust": "scheffe"}, "`adjust` must be one of"),
        ({"effect": "time", "model": "mixed"}, "`model` must be one of"),
        ({"effect": "time", "simple": "time"}, "`simple` factor 'time'"),
        ({}, "`effect` is required"),
    ],
)
def test_argument_errors(kwargs, message):
    _, long = wide_random(1)
    with pytest.raises(ValueError, match=message):
        pairwise(long, within="time", **kwargs)
