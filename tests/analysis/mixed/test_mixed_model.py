"""mixed_model against lme4 + lmerTest (Satterthwaite) and emmeans, from
tests/r/make_mixed_fixtures.R (tests/fixtures/analysis/mixed.json)."""

import json

import numpy as np
import pandas as pd
import pytest
from helpers.paths import TESTS
from perceptlab.analysis.anova.repeated_measures import rm_anova
from perceptlab.analysis.mixed.model import mixed_model, mixed_pairwise, parse_random

FIXTURES = TESTS / "fixtures" / "analysis"
REF = json.loads((FIXTURES / "mixed.json").read_text())
CASES = {  # name: (csv, dv, subject, within, between, random, reml), as in the R script
    "crossed": (
        "smile61_holes",
        "response",
        "participant",
        ["smile", "head"],
        [],
        ["participant", "stimulus"],
        True,
    ),
    "slope": (
        "smile61_holes",
        "response",
        "participant",
        ["smile", "head"],
        [],
        ["head | participant", "stimulus"],
        True,
    ),
    "participant_only_ml": (
        "smile61_holes",
        "response",
        "participant",
        ["smile", "head"],
        [],
        ["participant"],
        False,
    ),
    "between": (
        "pingouin_mixed_unbalanced",
        "Scores",
        "Subject",
        ["Time"],
        ["Group"],
        ["Subject"],
        True,
    ),
    "linearity": (
        "linearity57",
        "response",
        "participant",
        ["space", "time", "smile", "character"],
        [],
        ["participant", "stimulus"],
        True,
    ),
}
_FITS: dict = {}


def fitted(name):
    if name not in _FITS:
        csv, dv, subject, within, between, random, reml = CASES[name]
        data = pd.read_csv(FIXTURES / f"{csv}.csv")
        _FITS[name] = mixed_model(data, dv, subject, within, between, random=random, reml=reml)
    return _FITS[name]


def canonical(name: str) -> str:
    """R orders an interaction's factors as the formula does; compare them as sets."""
    return ":".join(sorted(name.split(":")))


@pytest.mark.parametrize("name", list(CASES))
def test_type3_satterthwaite_tests_match_lmertest(name):
    # expected: anova(lmer(...), type = 3, ddf = "Satterthwaite") with contr.sum; the fit
    # involves an optimiser, so 1e-4 (p, the most sensitive, typically agrees to 1e-5)
    res = fitted(name)
    ref = pd.DataFrame(REF[name]["anova"])
    ref.index = ref.effect.map(canonical)
    mine = res.tests.set_index(res.tests.effect.map(canonical)).loc[ref.index]
    assert list(mine.df1) == list(ref.df1)
    for col in ["df2", "F", "p"]:
        np.testing.assert_allclose(mine[col], ref[col], rtol=1e-4, err_msg=col)


@pytest.mark.parametrize("name", list(CASES))
def test_fixed_effects_variances_and_likelihood_match_lme4(name):
    # expected: summary(fit)$coefficients (SE from (X'V^-1X)^-1, Satterthwaite df),
    # as.data.frame(VarCorr(fit)), sigma(fit), logLik(fit)
    res = fitted(name)
    ref = pd.DataFrame(REF[name]["fixed"])
    ref.index = ref.term.map(canonical)
    mine = res.fixed.set_index(res.fixed.term.map(canonical)).loc[ref.index]
    np.testing.assert_allclose(mine.estimate, ref.estimate, rtol=1e-6, atol=1e-8)
    for col in ["se", "df", "t"]:
        np.testing.assert_allclose(mine[col], ref[col], rtol=1e-4, err_msg=col)
    var = pd.DataFrame(REF[name]["variance"])
    np.testing.assert_allclose(res.variance.vcov, var.vcov, rtol=1e-4, atol=1e-8)
    assert list(res.variance.group) == list(var.group)
    assert res.sigma == pytest.approx(REF[name]["sigma"], rel=1e-6)
    assert res.loglik == pytest.approx(REF[name]["logLik"], rel=1e-9)
    assert res.n_obs == REF[name]["n"]


def posthoc_families():
    for name in CASES:
        rows = pd.DataFrame(REF[name].get("posthoc") or [])
        if rows.empty:
            continue
        for (spec, adjust), ref in rows.groupby(["spec", "adjust"], sort=False):
            yield pytest.param(name, spec, adjust, ref, id=f"{name}-{spec}-{adjust}")


@pytest.mark.parametrize("name, spec, adjust, ref", list(posthoc_families()))
def test_pairs_match_emmeans_satterthwaite(name, spec, adjust, ref):
    # expected: pairs(emmeans(fit, spec)) with emm_options(lmer.df = "satterthwaite")
    res = fitted(name)
    if "|" in spec:
        target, by = spec.split("|")
        mine = mixed_pairwise(res, f"{target}:{by}", adjust, simple=target)
    else:
        mine = mixed_pairwise(res, spec, adjust)
    assert len(mine) == len(ref) and set(mine.model) == {"mixed"}
    ref = ref.set_index([ref.by.fillna(""), ref.contrast])
    mine = mine.set_index([mine.by.fillna(""), mine.contrast]).loc[ref.index]
    np.testing.assert_allclose(mine.estimate, ref.estimate, rtol=1e-6, atol=1e-8)
    for col in ["se", "df", "t", "p_adj", "ci_low", "ci_high"]:
        np.testing.assert_allclose(mine[col], ref[col], rtol=1e-4, err_msg=col)


def test_balanced_one_way_is_the_univariate_rm_anova():
    # balanced, one trial per cell, random intercept: F and df equal the sphericity-assuming
    # RM ANOVA's (Maxwell & Delaney 2004, ch. 15), df2 = (N - 1)(k - 1) = 45
    rng = np.random.default_rng(4)
    rows = [(p, f"a{j}", 0.4 * j + rng.normal()) for p in range(16) for j in range(4)]
    data = pd.DataFrame(rows, columns=["participant", "A", "response"])
    data["response"] += rng.normal(0, 1, 16)[data.participant]
    lmm = mixed_model(data, within="A").tests.set_index("effect")
    aov = rm_anova(data, within="A").anova.set_index("effect")
    assert lmm.loc["A", "F"] == pytest.approx(aov.loc["A", "F"], rel=1e-6)
    assert lmm.loc["A", "df2"] == pytest.approx(45, rel=1e-6)


def test_missing_dv_rows_are_counted():
    data = pd.read_csv(FIXTURES / "smile61_holes.csv")
    data.loc[:9, "response"] = np.nan
    res = mixed_model(data, within=["smile", "head"], random=["participant"])
    assert res.dropped == [{"rows": 10, "reason": "missing response"}]
    assert res.n_obs == len(data) - 10


def test_random_terms_parse_and_bad_names_are_refused():
    assert parse_random(["participant", "head | participant"]) == [
        ("participant", []),
        ("participant", ["head"]),
    ]
    data = pd.read_csv(FIXTURES / "smile61_holes.csv")
    with pytest.raises(ValueError, match="random-effect column 'clip'"):
        mixed_model(data, within="smile", random=["participant", "clip"])
    with pytest.raises(ValueError, match="random slope 'speed'"):
        mixed_model(data, within="smile", random=["speed | participant"])
    with pytest.raises(ValueError, match="factor 'B'"):
        mixed_model(data, within=["smile", "B"])


@pytest.mark.parametrize(
    "spelling",
    ["1+head|participant", "1 + head | participant", "head|participant", " head | participant "],
)
def test_a_random_slope_reads_the_same_with_or_without_spaces(spelling):
    # "1+head|participant" once read as a slope named "1+head": the "1 +" was cut only with spaces
    assert parse_random([spelling]) == [("participant", ["head"])]
    assert parse_random("1 + head + smile | participant") == [("participant", ["head", "smile"])]
    rng = np.random.default_rng(5)
    data = pd.DataFrame(
        [
            (p, h, t, rng.normal() + p % 3 + (h == "yes") * (1 + p % 2))
            for p in range(10)
            for h in ["no", "yes"]
            for t in range(3)
        ],
        columns=["participant", "head", "trial", "response"],
    )
    spaced = mixed_model(data, within="head", random=["1 + head | participant"])
    packed = mixed_model(data, within="head", random=[spelling])
    pd.testing.assert_frame_equal(packed.tests, spaced.tests)
    pd.testing.assert_frame_equal(packed.variance, spaced.variance)
    assert "head1" in set(spaced.variance["var1"])  # the slope's variance: a slope was fitted


def test_random_terms_refuse_what_they_cannot_mean():
    for bad, message in [
        ("0 + head | participant", "without its intercept"),
        ("head + head | participant", "a slope twice"),
        ("head | ", "names no grouping column"),
        ("head + | participant", "is not a factor name"),
        ("a | b | c", "more than one"),
    ]:
        with pytest.raises(ValueError, match=message):
            parse_random([bad])
