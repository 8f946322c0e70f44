"""The pooled-error ANOVA against R's aov(y ~ A*B + Error(participant)) on the cell means."""

import json

import numpy as np
import pandas as pd
import pytest
from helpers.paths import TESTS
from perceptlab.analysis.anova.repeated_measures import rm_anova

FIXTURES = TESTS / "fixtures" / "analysis"
WITHIN_ONLY = {  # as in tests/r/make_fixtures.R (pooled = TRUE)
    "md_12_1": ("rt", "id", ["angle", "noise"]),
    "statsmodels_rm": ("DV", "id", ["A", "B", "D"]),
    "profiles43": ("response", "participant", ["profile", "duration", "character"]),
    "linearity57": ("response", "participant", ["space", "time", "smile", "character"]),
    "smile61": ("response", "participant", ["smile", "head"]),
}


@pytest.mark.parametrize("name", list(WITHIN_ONLY))
def test_pooled_error_matches_aov_error_participant(name):
    # expected: summary(aov(y ~ <within> + Error(id))) in tests/fixtures/analysis/<name>.json
    dv, subject, within = WITHIN_ONLY[name]
    ref = pd.DataFrame(json.loads((FIXTURES / f"{name}.json").read_text())["pooled"])
    data = pd.read_csv(FIXTURES / f"{name}.csv")
    mine = rm_anova(data, dv, subject, within, error="pooled").anova.set_index("effect")
    ref = ref.set_index("effect").loc[mine.index]
    for col in ["df1", "df2", "SS", "SSE", "F", "p"]:
        np.testing.assert_allclose(mine[col], ref[col], rtol=1e-6, atol=1e-300, err_msg=col)
    assert mine[["eps_gg", "eps_hf", "p_gg", "p_hf"]].isna().all().all()


def test_thesis_shapes_give_the_thesis_degrees_of_freedom():
    # Thesis Ch3 Exp1: F(1, 840) with 57 participants x 16 cells; Ch4 Exp1: F(3, 420) and
    # F(1, 420) with 61 x 8. (The data are simulated; only the df are the thesis's.)
    lin = pd.read_csv(FIXTURES / "linearity57.csv")
    within = ["space", "time", "smile", "character"]
    anova = rm_anova(lin, within=within, error="pooled").anova.set_index("effect")
    assert set(zip(anova.df1, anova.df2, strict=True)) == {(1, 840)}
    sm = pd.read_csv(FIXTURES / "smile61.csv")
    anova = rm_anova(sm, within=["smile", "head"], error="pooled").anova.set_index("effect")
    assert (anova.loc["smile", "df1"], anova.loc["smile", "df2"]) == (3, 420)
    assert (anova.loc["head", "df1"], anova.loc["head", "df2"]) == (1, 420)
    assert (anova.loc["smile:head", "df1"], anova.loc["smile:head", "df2"]) == (3, 420)


def test_between_effects_keep_the_between_error():
    data = pd.read_csv(FIXTURES / "characters178.csv")
    args = ("response", "participant", ["smile", "sample"], ["character"])
    pooled = rm_anova(data, *args, error="pooled").anova.set_index("effect")
    separate = rm_anova(data, *args).anova.set_index("effect")
    assert pooled.loc["character", "F"] == pytest.approx(separate.loc["character", "F"])
    assert pooled.loc["smile", "df2"] == 175 * 23  # (N - groups) x (cells - 1)


def test_unknown_error_is_refused():
    data = pd.read_csv(FIXTURES / "md_12_1.csv")
    with pytest.raises(ValueError, match="`error` must be one of"):
        rm_anova(data, "rt", "id", ["angle", "noise"], error="mixed")
