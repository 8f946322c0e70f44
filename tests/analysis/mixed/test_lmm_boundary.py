"""The REML fit near the participant variance's bound 0, against lme4 + lmerTest.

Expected values: tests/r/make_mixed_fixtures.R run as ``Rscript tests/r/make_mixed_fixtures.R
boundary`` (tests/fixtures/analysis/mixed_boundary.json, from flat30.csv: ratings where
participants barely differ). The search once stopped on the bound (variance 0, REML criterion
6506.539) where lme4 finds variance 1.99 and criterion 6506.499.
"""

import json

import numpy as np
import pandas as pd
import pytest
from helpers.paths import TESTS
from perceptlab.analysis.mixed._lmm import LinearMixedModel, Term
from perceptlab.analysis.mixed.model import mixed_model

FIXTURES = TESTS / "fixtures" / "analysis"
REF = json.loads((FIXTURES / "mixed_boundary.json").read_text())
WITHIN, BETWEEN = ["smile_type", "sample"], ["character"]  # as REF["formula"]


@pytest.fixture(scope="module")
def flat():
    data = pd.read_csv(FIXTURES / "flat30.csv", dtype={"participant": str, "sample": str})
    return mixed_model(data, "response", "participant", within=WITHIN, between=BETWEEN)


def canonical(name: str) -> str:
    """R orders an interaction's factors as the formula does; compare them as sets."""
    return ":".join(sorted(name.split(":")))


def test_the_fit_leaves_the_bound_for_lme4s_optimum(flat):
    # expected: REMLcrit(fit) and as.data.frame(VarCorr(fit)) of
    # lmer(response ~ smile_type * sample * character + (1 | participant), REML = TRUE);
    # REMLcrit_at_theta0 = as.function(fit)(0), the criterion where the search once stopped
    crit = -2 * flat.loglik
    assert crit == pytest.approx(REF["REMLcrit"], rel=1e-9)
    assert crit < REF["REMLcrit_at_theta0"] - 0.03  # 6506.499 against 6506.539
    var = pd.DataFrame(REF["variance"])
    assert list(flat.variance.group) == list(var.group) == ["participant", "Residual"]
    np.testing.assert_allclose(flat.variance.vcov, var.vcov, rtol=1e-4, atol=1e-8)
    assert flat.variance.vcov.iloc[0] > 1.9  # lme4: 1.99045, not the bound's 0
    assert flat.sigma == pytest.approx(REF["sigma"], rel=1e-6)  # sigma(fit)
    assert flat.loglik == pytest.approx(REF["logLik"], rel=1e-9)  # logLik(fit)
    assert flat.converged and flat.n_obs == REF["n"]


@pytest.mark.parametrize("table", ["contest", "anova"])
def test_type3_satterthwaite_tests_match_lmertest(flat, table):
    # expected: "contest", contest(fit, L, joint = TRUE) with L the rows of the identity on
    # each term's contr.sum coefficients; "anova", anova(fit, type = 3, ddf = "Satterthwaite"),
    # the same tests but for stray entries (<= 2.6e-6) in its L on other coefficients, which
    # move smile_type's F (0.0061) by 1.5e-6, hence the absolute tolerance on F there.
    # The between factor's df2 is 27 off the bound (648, the residual df, on it).
    ref = pd.DataFrame(REF[table])
    ref.index = ref.effect.map(canonical)
    mine = flat.tests.set_index(flat.tests.effect.map(canonical)).loc[ref.index]
    assert list(mine.df1) == list(ref.df1)
    for col in ["df2", "F", "p"]:
        atol = 1e-5 if (table, col) == ("anova", "F") else 0.0
        np.testing.assert_allclose(mine[col], ref[col], rtol=1e-4, atol=atol, err_msg=col)
    assert mine.loc["character", "df2"] == pytest.approx(27.0, rel=1e-4)


def test_fixed_effects_match_lme4(flat):
    # expected: summary(fit)$coefficients (estimate, SE, Satterthwaite df, t)
    ref = pd.DataFrame(REF["fixed"])
    ref.index = ref.term.map(canonical)
    mine = flat.fixed.set_index(flat.fixed.term.map(canonical)).loc[ref.index]
    np.testing.assert_allclose(mine.estimate, ref.estimate, rtol=1e-6, atol=1e-8)
    for col in ["se", "df", "t"]:
        np.testing.assert_allclose(mine[col], ref[col], rtol=1e-4, err_msg=col)


def test_an_optimum_on_the_bound_stays_exactly_there():
    # every participant rates the same four values, in another order over the cells: the
    # participants' means are equal, the participant mean square 0, so the REML variance
    # (balanced: max(0, (MS_participant - MS_residual) / 4), Searle, Casella & McCulloch
    # 1992, section 3.8) is on its bound
    values = np.array([1.0, 3.0, 4.0, 8.0])
    rows = [
        (p, f"a{j}", v)
        for p in range(8)
        for j, v in enumerate(np.roll(values, p % 4) + 0.5 * np.arange(4) - 0.75)
    ]
    data = pd.DataFrame(rows, columns=["participant", "A", "response"])
    assert data.groupby("participant").response.mean().nunique() == 1
    res = mixed_model(data, within="A")
    assert res.variance.vcov.iloc[0] == 0.0
    assert res.converged


def test_the_deviance_ignores_a_cholesky_columns_sign():
    # the fit searches across the bound and folds back: T and T with a column negated
    # give the same T T', so the same V and deviance (random intercept and slope)
    rng = np.random.default_rng(11)
    groups, per = 9, 12
    g = np.repeat(np.arange(groups), per)
    slope = np.tile(np.repeat([-1.0, 1.0], per // 2), groups)
    y = rng.normal(size=groups)[g] + 0.5 * rng.normal(size=groups)[g] * slope
    y = y + 0.3 * slope + rng.normal(size=len(g))
    x = np.column_stack([np.ones_like(slope), slope])
    z = np.zeros((len(g), 2 * groups))
    z[np.arange(len(g)), 2 * g], z[np.arange(len(g)), 2 * g + 1] = 1.0, slope
    model = LinearMixedModel(y, x, z, [Term("g", ("(Intercept)", "A1"), groups)])
    theta = np.array([0.8, -0.3, 0.4])  # T = [[0.8, 0], [-0.3, 0.4]], column by column
    for flipped in ([-0.8, 0.3, 0.4], [0.8, -0.3, -0.4], [-0.8, 0.3, -0.4]):
        flipped = np.array(flipped)
        assert model.profiled_deviance(flipped) == pytest.approx(
            model.profiled_deviance(theta), rel=1e-12
        )
        np.testing.assert_array_equal(model.fold(flipped), theta)
