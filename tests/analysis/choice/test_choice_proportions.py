"""Choice (2AFC) analysis against R: binom.test, p.adjust and glm on the difference design.

The data and every expected number come from tests/r/make_choice_fixtures.R (base R; the R
call is beside each comparison and in the fixture's ``call`` fields).
"""

import json

import numpy as np
import pandas as pd
import pytest
from helpers.paths import TESTS
from perceptlab.analysis import bradley_terry, bradley_terry_test, order_bias, pair_proportions

FIXTURES = TESTS / "fixtures"
R = json.loads((FIXTURES / "choice_fixtures.json").read_text())
TOL = 1e-6


@pytest.fixture(scope="module")
def trials() -> pd.DataFrame:
    return pd.read_csv(FIXTURES / "choice_trials.csv", dtype={"duration": "string"})


def test_pair_proportions_match_binom_test(trials):
    got = pair_proportions(trials)
    assert len(got) == len(R["pairs"]) == 6
    for row, ref in zip(got.to_dict("records"), R["pairs"], strict=True):
        assert (row["alternative_a"], row["alternative_b"]) == (
            ref["alternative_a"],
            ref["alternative_b"],
        )
        assert (row["n"], row["k"]) == (ref["n"], ref["k"])
        # binom.test(k, n, p = 0.5)$p.value and $conf.int
        assert row["p"] == pytest.approx(ref["p"], abs=TOL), ref["call"]
        assert row["ci_low"] == pytest.approx(ref["ci_low"], abs=TOL), ref["call"]
        assert row["ci_high"] == pytest.approx(ref["ci_high"], abs=TOL), ref["call"]
        # p.adjust(p, "holm")
        assert row["p_adj"] == pytest.approx(ref["p_holm"], abs=TOL)
        assert row["participants"] == 6
    assert "pooled over participants" in got.attrs["note"]


def test_pair_proportions_bonferroni_and_level(trials):
    got = pair_proportions(trials, adjust="bonferroni", ci=0.90)
    # p.adjust(p, "bonferroni")
    assert got["p_adj"].tolist() == pytest.approx([r["p_bonferroni"] for r in R["pairs"]], abs=TOL)
    # binom.test(k, n, conf.level = 0.90)$conf.int of the first pair
    ref = R["pairs_ci90_first"]
    assert got.loc[0, ["ci_low", "ci_high"]].tolist() == pytest.approx(
        [ref["ci_low"], ref["ci_high"]], abs=TOL
    )


def test_pair_column_names_pairs_and_is_checked(trials):
    named = trials.assign(stimulus=np.where(trials["profile"].notna(), "same", "other"))
    with pytest.raises(ValueError, match="has 4 alternatives"):
        pair_proportions(named)
    labelled = trials.assign(
        stimulus=[" / ".join(sorted(p)) for p in zip(trials.chosen, trials.unchosen, strict=True)]
    )
    got = pair_proportions(labelled)
    assert got["pair"].iloc[0] == "SL-11 / SL-9"
    assert got["k"].tolist() == [r["k"] for r in R["pairs"]]
    with pytest.raises(ValueError, match="`adjust` must be one of"):
        pair_proportions(trials, adjust="tukey")


def test_order_bias_matches_binom_test(trials):
    ref = R["order_bias"]  # binom.test(sum(response == 1), n)
    for data in (trials, trials.drop(columns="response")):  # response, else first == chosen
        got = order_bias(data)
        assert (got["n"], got["k"]) == (ref["n"], ref["k"])
        assert got["p"] == pytest.approx(ref["p"], abs=TOL), ref["call"]
        assert got["ci_low"] == pytest.approx(ref["ci_low"], abs=TOL), ref["call"]
        assert got["ci_high"] == pytest.approx(ref["ci_high"], abs=TOL), ref["call"]
    with pytest.raises(ValueError, match="1 or 2"):
        order_bias(trials.assign(response=3))


def _check_fit(got: pd.DataFrame, ref: dict) -> None:
    # glm(cbind(wins, n - wins) ~ 0 + X, family = binomial): coef and SE; reference 0, no SE
    assert got["item"].tolist() == ref["items"]
    assert got["scale"].tolist() == pytest.approx(ref["scale"], abs=TOL), ref["call"]
    assert np.isnan(got["se"].iloc[0]) and ref["se"][0] is None
    assert got["se"].iloc[1:].tolist() == pytest.approx(ref["se"][1:], abs=TOL), ref["call"]
    assert got["worth"].sum() == pytest.approx(1.0)


def test_bradley_terry_of_stimuli_matches_glm(trials):
    got = bradley_terry(trials)
    _check_fit(got, R["bt_stimuli"])
    z = 1.959963984540054  # qnorm(0.975)
    row = got.iloc[3]
    assert row["ci_low"] == pytest.approx(row["scale"] - z * row["se"], abs=1e-12)
    assert got["n_comparisons"].tolist() == [72] * 4
    assert got["wins"].sum() == len(trials)


def test_bradley_terry_reference_shifts_scale(trials):
    got = bradley_terry(trials, reference="model-9")
    ref = np.array(R["bt_stimuli"]["scale"])
    assert got["scale"].tolist() == pytest.approx((ref - ref[3]).tolist(), abs=TOL)
    with pytest.raises(ValueError, match="reference 'nope'"):
        bradley_terry(trials, reference="nope")


def test_bradley_terry_test_matches_glm_deviances(trials):
    ref = R["bt_stimuli"]
    got = bradley_terry_test(trials).iloc[0]
    # null.deviance - deviance, on df.null - df.residual = 3 df; pchisq(..., lower.tail = FALSE)
    assert got["chi2"] == pytest.approx(ref["lr"], abs=TOL)
    assert got["df"] == ref["df_null"] - ref["df_residual"] == 3
    assert got["p"] == pytest.approx(ref["lr_p"], abs=TOL)
    assert got["deviance"] == pytest.approx(ref["deviance"], abs=TOL)  # fit$deviance
    assert got["deviance_df"] == ref["df_residual"]


def test_bradley_terry_of_levels_and_by(trials):
    got = bradley_terry(trials, "chosen_level", "unchosen_level")
    _check_fit(got, R["bt_levels"])
    assert got.attrs["dropped"] == trials["chosen_level"].isna().sum() == 96
    by = bradley_terry(trials, "chosen_level", "unchosen_level", by="duration")
    assert by["duration"].unique().tolist() == ["11", "9"]
    for value in ("11", "9"):
        _check_fit(by[by.duration == value].drop(columns="duration"), R["bt_by_duration"][value])
    tests = bradley_terry_test(trials, "chosen_level", "unchosen_level", by="duration")
    assert tests["chi2"].tolist() == pytest.approx(
        [R["bt_by_duration"][v]["lr"] for v in ("11", "9")], abs=TOL
    )


@pytest.mark.parametrize(
    ("chosen", "unchosen", "message"),
    [
        ("AAB", "BCC", "item 'A' was chosen in all its 2 comparisons"),
        ("ABAB", "BCCA", "item 'C' lost all its 2 comparisons"),
        ("ABCD", "BADC", "not connected: the item sets \\[\\['A', 'B'\\], \\['C', 'D'\\]\\]"),
        ("ABACDB", "BACDCD", "items \\['C', 'D'\\] never won against the others"),
    ],
)
def test_bradley_terry_says_why_there_is_no_estimate(chosen, unchosen, message):
    data = pd.DataFrame({"chosen": list(chosen), "unchosen": list(unchosen)})
    with pytest.raises(ValueError, match=message):
        bradley_terry(data)
    with pytest.raises(ValueError, match=message):
        bradley_terry_test(data)


def test_bradley_terry_by_names_the_group():
    data = pd.DataFrame({"chosen": list("ABAA"), "unchosen": list("BABB"), "block": [1, 1, 2, 2]})
    with pytest.raises(ValueError, match="for block = 2"):
        bradley_terry(data, by="block")
    with pytest.raises(ValueError, match="same chosen and unchosen"):
        bradley_terry(pd.DataFrame({"chosen": ["A", "B"], "unchosen": ["A", "A"]}))
