"""Planned contrasts (polynomial and custom) against emmeans' contrast(), from
tests/r/make_contrast_fixtures.R (tests/fixtures/analysis/contrasts.json)."""

import json
import re

import numpy as np
import pandas as pd
import pytest
from helpers.paths import TESTS
from perceptlab.analysis import planned_contrasts
from perceptlab.analysis.anova._contrasts import poly_weights
from perceptlab.analysis.anova.contrast_spec import parse_contrast
from perceptlab.analysis.anova.planned import mixed_contrasts
from perceptlab.analysis.mixed.model import mixed_model
from perceptlab.analysis.report.result import analyze

FIXTURES = TESTS / "fixtures" / "analysis"
REF = json.loads((FIXTURES / "contrasts.json").read_text())
_FITS: dict = {}


def frame(name: str) -> pd.DataFrame:
    """The design's data with every factor in the level order R used (recorded in the fixture)."""
    design = REF["designs"][name]
    data = pd.read_csv(FIXTURES / design["file"])
    for factor, levels in design["levels"].items():
        values = data[factor].map(lambda v: str(int(v)) if isinstance(v, float) else str(v))
        data[factor] = pd.Categorical(values, categories=levels)
    return data


def args(name: str) -> tuple:
    d = REF["designs"][name]
    return d["dv"], d["subject"], list(d["within"]), list(d["between"])


def mixed_fit(name: str):
    if name not in _FITS:
        random = re.findall(r"\(1 \| (\w+)\)", REF["designs"][name]["random"])
        _FITS[name] = mixed_model(frame(name), *args(name), random=random)
    return _FITS[name]


CASES = [
    pytest.param(c, id=f"{c['design']}-{c['spec'][:30]}-{c['model']}-{c['adjust']}")
    for c in REF["cases"]
]


@pytest.mark.parametrize("case", CASES)
def test_contrasts_match_emmeans(case):
    # expected: case["r_call"] in tests/r/make_contrast_fixtures.R, e.g.
    # contrast(emmeans(afex_fit, ~duration, model = "univariate"), method = "poly")
    name, model, adjust = case["design"], case["model"], case["adjust"]
    if model == "mixed":
        mine = mixed_contrasts(mixed_fit(name), case["spec"], adjust)
    else:
        options = (
            {"model": "univariate", "error": "pooled"} if model == "pooled" else {"model": model}
        )
        mine = planned_contrasts(
            frame(name), *args(name), contrast=case["spec"], adjust=adjust, **options
        )
    ref = pd.DataFrame(case["rows"])
    assert len(mine) == len(ref) and set(mine.model) == {model}
    assert set(mine.adjust) == {adjust}
    ref = ref.set_index([ref.by.fillna(""), ref.contrast])
    mine = mine.set_index([mine.by.fillna(""), mine.contrast]).loc[ref.index]
    # 1e-6 where the model is closed-form; 1e-4 where lme4's optimiser is involved
    rtol = 1e-4 if model == "mixed" else 1e-6
    np.testing.assert_allclose(mine.estimate, ref.estimate, rtol=1e-6, atol=1e-8)
    for col in ["se", "df", "t", "p", "p_adj", "ci_low", "ci_high"]:
        np.testing.assert_allclose(mine[col], ref[col], rtol=rtol, atol=1e-12, err_msg=col)


def test_poly_weights_are_emmeans_integers_whatever_the_spacing():
    # emmeans::poly.emmc(1:5): linear -2..2, quadratic 2 -1 -2 -1 2, cubic -1 2 0 -2 1,
    # quartic 1 -4 6 -4 1 (the classical tables, e.g. Maxwell & Delaney 2004, Table A.10)
    weights, names = poly_weights(5)
    assert names == ["linear", "quadratic", "cubic", "quartic"]
    assert weights.tolist() == [
        [-2, -1, 0, 1, 2],
        [2, -1, -2, -1, 2],
        [-1, 2, 0, -2, 1],
        [1, -4, 6, -4, 1],
    ]
    # doses 1, 2, 4, 8 get the same weights as equally spaced levels (emmeans' choice)
    dose = [c for c in REF["cases"] if c["spec"] == "dose=poly"][0]
    data = frame("dose22")
    linear = planned_contrasts(data, *args("dose22"), contrast="dose=poly").iloc[0]
    means = data.groupby("dose", observed=True).response.mean().to_numpy()
    # balanced groups would make this exact; with unequal n the EMM weights groups equally
    emm = (
        data.groupby(["group", "dose"], observed=True)
        .response.mean()
        .groupby("dose", observed=True)
        .mean()
    )
    assert linear.estimate == pytest.approx(float(np.dot([-3, -1, 1, 3], emm)), rel=1e-12)
    assert linear.estimate != pytest.approx(float(np.dot([-3, -1, 1, 3], means)), rel=1e-6)
    assert dose["rows"][0]["estimate"] == pytest.approx(linear.estimate, rel=1e-9)


def test_within_only_linear_trend_is_the_paired_contrast_t_test():
    # one within factor, multivariate model: the contrast's t is the one-sample t of each
    # participant's contrast score (scipy.stats.ttest_1samp)
    from scipy import stats

    data = frame("profiles43")
    wide = data.groupby(["participant", "duration"], observed=True).response.mean().unstack()
    scores = wide.to_numpy() @ np.array([-3, -1, 1, 3])
    mine = planned_contrasts(data, "response", "participant", "duration", None, "duration=poly1")
    ref = stats.ttest_1samp(scores, 0)
    assert mine.t[0] == pytest.approx(ref.statistic, rel=1e-10)
    assert mine.p[0] == pytest.approx(ref.pvalue, rel=1e-8)
    assert mine.df[0] == len(scores) - 1


def test_bad_contrasts_say_what_is_wrong():
    data = frame("profiles43")
    call = ("response", "participant", ["profile", "duration"], None)
    with pytest.raises(ValueError, match="give 5 weights, one per level in this order: AL, "):
        planned_contrasts(data, *call, contrast="profile=x:1,-1")
    with pytest.raises(ValueError, match="'speed' is not one of the factors"):
        planned_contrasts(data, *call, contrast="speed=poly")
    with pytest.raises(ValueError, match="Tukey's range test is for pairwise"):
        planned_contrasts(data, *call, contrast="duration=poly", adjust="tukey")
    with pytest.raises(ValueError, match="degree 1 to 3, not 4"):
        planned_contrasts(data, *call, contrast="duration=poly4")
    for text, message in [
        ("duration", "must read EFFECT=poly"),
        ("duration=lin:1,x", "weight 'x' is not a number"),
        ("profile:duration=poly", "polynomial trends need one factor"),
        ("duration|duration=poly", "names a factor twice"),
        ("duration=a:1,-1;a:1,1", "uses a contrast name twice"),
    ]:
        with pytest.raises(ValueError, match=message):
            parse_contrast(text)
    assert parse_contrast("a=third:1/3,1/3,-2/3").weights[0][1][0] == pytest.approx(1 / 3)


def test_analyze_reports_contrasts_under_the_posthoc_error_model():
    data = frame("obk")
    res = analyze(
        data,
        "value",
        "id",
        ["phase", "hour"],
        ["treatment", "gender"],
        model="univariate",
        contrasts=["phase|treatment=poly"],
        contrast_adjust="none",
    )
    ref = [c for c in REF["cases"] if c["spec"] == "phase|treatment=poly"]
    ref = [c for c in ref if c["model"] == "univariate"][0]["rows"]
    assert [r["model"] for r in res["contrasts"]] == ["univariate"] * 6
    got = {(r["by"], r["contrast"]): r for r in res["contrasts"]}
    for row in ref:  # the same emmeans call as test_contrasts_match_emmeans
        assert got[(row["by"], row["contrast"])]["se"] == pytest.approx(row["se"], rel=1e-6)
    assert res["meta"]["contrast_adjust"] == "none"
