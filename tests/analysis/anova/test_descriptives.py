"""descriptives() against afex_plot's Cousineau-Morey SEs and direct pandas computations."""

import json

import numpy as np
import pandas as pd
import pytest
from helpers.paths import TESTS
from perceptlab.analysis.anova.descriptives import descriptives

FIXTURES = TESTS / "fixtures" / "analysis"
DESIGNS = {
    "md_12_1": ("rt", "id", ["angle", "noise"], []),
    "obk": ("value", "id", ["phase", "hour"], ["treatment", "gender"]),
}


@pytest.mark.parametrize("name", DESIGNS)
def test_cousineau_morey_and_emm_match_afex_plot(name):
    # expected: afex_plot(fit, ..., error = "within", return = "data") in <name>.json
    data = pd.read_csv(FIXTURES / f"{name}.csv")
    ref = json.loads((FIXTURES / f"{name}.json").read_text())["cousineau_morey"]
    dv, subject, within, between = DESIGNS[name]
    for table in ref:
        expected = pd.DataFrame(table)
        effect = expected["effect"].iloc[0]
        factors = effect.split(":")
        mine = descriptives(data, dv, subject, within, between, effects=[effect])
        mine[factors] = mine[factors].astype(str)
        merged = expected.merge(mine, on=["effect", *factors], suffixes=("_r", ""))
        assert len(merged) == len(expected)
        np.testing.assert_allclose(merged["se_cm"], merged["se_cm_r"], rtol=1e-6)
        np.testing.assert_allclose(merged["emm"], merged["mean_r"], rtol=1e-9)


def test_means_sd_se_n_match_pandas():
    data = pd.read_csv(FIXTURES / "obk.csv")
    mine = descriptives(
        data, "value", "id", ["phase", "hour"], ["treatment", "gender"], effects=["treatment:phase"]
    )
    per = data.groupby(["id", "treatment", "phase"]).value.mean().reset_index()
    ref = (
        per.groupby(["treatment", "phase"])
        .value.agg(["mean", "std", "count"])
        .rename(columns={"mean": "pandas_mean"})
        .reset_index()
    )
    merged = ref.merge(mine, on=["treatment", "phase"])
    assert len(merged) == 9
    np.testing.assert_allclose(merged["mean"], merged["pandas_mean"], rtol=1e-12)
    np.testing.assert_allclose(merged["sd"], merged["std"], rtol=1e-12)
    np.testing.assert_allclose(merged["se"], merged["std"] / np.sqrt(merged["count"]))
    assert (merged["n"] == merged["count"]).all()


def test_default_is_full_cells_and_all_lists_every_term():
    data = pd.read_csv(FIXTURES / "md_12_1.csv")
    cells = descriptives(data, "rt", "id", ["angle", "noise"])
    assert cells["effect"].unique().tolist() == ["angle:noise"] and len(cells) == 6
    every = descriptives(data, "rt", "id", ["angle", "noise"], effects="all")
    assert every["effect"].unique().tolist() == ["angle", "noise", "angle:noise"]


def test_between_only_effect_has_no_within_se():
    data = pd.read_csv(FIXTURES / "obk.csv")
    res = descriptives(data, "value", "id", "phase", ["treatment", "gender"], effects=["treatment"])
    assert res["se_cm"].isna().all()
    assert res["n"].tolist() == [4, 7, 5]  # obk.long: A 4, B 7, control 5 participants
