"""mixed_model(..., ddf="kenward-roger") against pbkrtest (KRmodcomp, vcovAdj) and emmeans
with lmer.df = "kenward-roger", from tests/r/make_kr_fixtures.R
(tests/fixtures/analysis/kenward_roger.json)."""

import json

import numpy as np
import pandas as pd
import pytest
from helpers.paths import TESTS
from perceptlab.analysis.mixed.model import mixed_model, mixed_pairwise

FIXTURES = TESTS / "fixtures" / "analysis"
REF = json.loads((FIXTURES / "kenward_roger.json").read_text())
MIXED = json.loads((FIXTURES / "mixed.json").read_text())
CASES = {  # name: (csv, dv, subject, within, between, random), as in the R script
    "crossed": (
        "smile61_holes",
        "response",
        "participant",
        ["smile", "head"],
        [],
        ["participant", "stimulus"],
    ),
    "slope": (
        "smile61_holes",
        "response",
        "participant",
        ["smile", "head"],
        [],
        ["head | participant", "stimulus"],
    ),
    "between": ("pingouin_mixed_unbalanced", "Scores", "Subject", ["Time"], ["Group"], ["Subject"]),
}
_FITS: dict = {}


def fitted(name):
    if name not in _FITS:
        csv, dv, subject, within, between, random = CASES[name]
        data = pd.read_csv(FIXTURES / f"{csv}.csv")
        _FITS[name] = mixed_model(
            data, dv, subject, within, between, random=random, ddf="kenward-roger"
        )
    return _FITS[name]


def canonical(name: str) -> str:
    return ":".join(sorted(name.split(":")))


@pytest.mark.parametrize("name", list(CASES))
def test_type3_tests_match_pbkrtest_krmodcomp(name):
    # expected: KRmodcomp(fit, L)$stats (ddf, Fstat = F.scaling * Wald / q, p.value), L the
    # rows of one term's contr.sum coefficients; the fit involves an optimiser, hence 1e-4
    res = fitted(name)
    ref = pd.DataFrame(REF[name]["kr"])
    ref.index = ref.effect.map(canonical)
    mine = res.tests.set_index(res.tests.effect.map(canonical)).loc[ref.index]
    assert list(mine.df1) == list(ref.df1)
    for col in ["df2", "F", "p"]:
        np.testing.assert_allclose(mine[col], ref[col], rtol=1e-4, err_msg=col)
    # and they are not Satterthwaite's (anova(fit, ddf = "Satterthwaite") in mixed.json,
    # make_mixed_fixtures.R): 7.97 against Kenward-Roger's 8.0002 for the crossed fit
    satt = {canonical(r["effect"]): r["df2"] for r in MIXED[name]["anova"]}
    if name == "crossed":
        for effect, df2 in mine.df2.items():
            assert abs(df2 / satt[effect] - 1) > 1e-3


@pytest.mark.parametrize("name", list(CASES))
def test_fixed_effects_use_the_adjusted_covariance(name):
    # expected: summary(fit, ddf = "Kenward-Roger")$coefficients: SE from vcovAdj (Phi_A),
    # df from pbkrtest::Lb_ddf
    res = fitted(name)
    ref = pd.DataFrame(REF[name]["fixed"])
    ref.index = ref.term.map(canonical)
    mine = res.fixed.set_index(res.fixed.term.map(canonical)).loc[ref.index]
    np.testing.assert_allclose(mine.estimate, ref.estimate, rtol=1e-6, atol=1e-8)
    for col in ["se", "df", "t", "p"]:
        np.testing.assert_allclose(mine[col], ref[col], rtol=1e-4, atol=1e-12, err_msg=col)


def families():
    for name in CASES:
        rows = pd.DataFrame(REF[name].get("posthoc") or [])
        if rows.empty:
            continue
        for (spec, adjust), ref in rows.groupby(["spec", "adjust"], sort=False):
            yield pytest.param(name, spec, adjust, ref, id=f"{name}-{spec}-{adjust}")


@pytest.mark.parametrize("name, spec, adjust, ref", list(families()))
def test_pairs_match_emmeans_kenward_roger(name, spec, adjust, ref):
    # expected: pairs(emmeans(fit, spec)) with emm_options(lmer.df = "kenward-roger")
    res = fitted(name)
    if "|" in spec:
        target, by = spec.split("|")
        mine = mixed_pairwise(res, f"{target}:{by}", adjust, simple=target)
    else:
        mine = mixed_pairwise(res, spec, adjust)
    ref = ref.set_index([ref.by.fillna(""), ref.contrast])
    mine = mine.set_index([mine.by.fillna(""), mine.contrast]).loc[ref.index]
    np.testing.assert_allclose(mine.estimate, ref.estimate, rtol=1e-6, atol=1e-8)
    for col in ["se", "df", "t", "p_adj"]:
        np.testing.assert_allclose(mine[col], ref[col], rtol=1e-4, err_msg=col)


def test_kenward_roger_needs_reml_and_a_known_method():
    data = pd.read_csv(FIXTURES / "pingouin_mixed_unbalanced.csv")
    call = ("Scores", "Subject", ["Time"], ["Group"])
    with pytest.raises(ValueError, match="need a REML fit"):
        mixed_model(data, *call, reml=False, ddf="kenward-roger")
    with pytest.raises(ValueError, match="`ddf` must be one of"):
        mixed_model(data, *call, ddf="containment")


def contrast_families():
    for name in CASES:
        rows = pd.DataFrame(REF[name].get("contrasts") or [])
        if rows.empty:
            continue
        for (spec, adjust), ref in rows.groupby(["spec", "adjust"], sort=False):
            yield pytest.param(name, spec, adjust, ref, id=f"{name}-{spec[:20]}-{adjust}")


@pytest.mark.parametrize("name, spec, adjust, ref", list(contrast_families()))
def test_planned_contrasts_match_emmeans_kenward_roger(name, spec, adjust, ref):
    # expected: contrast(emmeans(fit, ~...), method, adjust) with lmer.df = "kenward-roger"
    # (make_kr_fixtures.R): SEs from vcovAdj, df from pbkrtest::Lb_ddf
    from perceptlab.analysis.anova.planned import mixed_contrasts

    mine = mixed_contrasts(fitted(name), spec, adjust)
    assert len(mine) == len(ref)
    ref = ref.set_index([ref.by.fillna(""), ref.contrast])
    mine = mine.set_index([mine.by.fillna(""), mine.contrast]).loc[ref.index]
    np.testing.assert_allclose(mine.estimate, ref.estimate, rtol=1e-6, atol=1e-8)
    for col in ["se", "df", "t", "p_adj", "ci_low", "ci_high"]:
        np.testing.assert_allclose(mine[col], ref[col], rtol=1e-4, err_msg=col)
