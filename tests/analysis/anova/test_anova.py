"""rm_anova against R (afex / car), published values, statsmodels and pingouin."""

import json
import warnings

import numpy as np
import pandas as pd
import pingouin as pg
import pytest
from helpers.paths import TESTS
from perceptlab.analysis.anova.repeated_measures import rm_anova
from statsmodels.stats.anova import AnovaRM

FIXTURES = TESTS / "fixtures" / "analysis"

# name: (dv, subject, within, between) of each data set in tests/r/make_fixtures.R
DESIGNS = {
    "md_12_1": ("rt", "id", ["angle", "noise"], []),
    "obk": ("value", "id", ["phase", "hour"], ["treatment", "gender"]),
    "statsmodels_rm": ("DV", "id", ["A", "B", "D"], []),
    "profiles43": ("response", "participant", ["profile", "duration", "character"], []),
    "characters178": ("response", "participant", ["smile", "sample"], ["character"]),
    "w4b2": ("response", "participant", ["A", "B", "C", "D"], ["grp", "site"]),
    "pingouin_mixed_unbalanced": ("Scores", "Subject", ["Time"], ["Group"]),
}


def load(name):
    data = pd.read_csv(FIXTURES / f"{name}.csv")
    ref = json.loads((FIXTURES / f"{name}.json").read_text())
    return data, ref


def fit(name):
    data, ref = load(name)
    dv, subject, within, between = DESIGNS[name]
    return rm_anova(data, dv, subject, within, between), ref


def assert_matches(mine: pd.DataFrame, theirs: list[dict], keys: list[str], rtol=1e-6):
    ref = pd.DataFrame(theirs).drop(columns=["_row"], errors="ignore")
    assert len(ref) == len(mine), f"{len(mine)} rows, reference has {len(ref)}"
    merged = ref.merge(mine, on=keys, suffixes=("_ref", ""), how="left", validate="1:1")
    for col in [c for c in ref.columns if c not in keys]:
        expected = merged[f"{col}_ref"].astype(float).to_numpy()
        got = merged[col].astype(float).to_numpy()
        defined = ~np.isnan(expected)
        np.testing.assert_allclose(
            got[defined], expected[defined], rtol=rtol, atol=1e-300, err_msg=f"column {col}"
        )


@pytest.mark.parametrize("name", DESIGNS)
def test_anova_table_matches_afex_car(name):
    # expected: tests/fixtures/analysis/<name>.json, from afex::aov_ez + car::Anova (type 3)
    res, ref = fit(name)
    assert_matches(res.anova, ref["anova"], ["effect"])


@pytest.mark.parametrize("name", DESIGNS)
def test_mauchly_matches_car(name):
    # expected: summary(car::Anova)$sphericity.tests, in <name>.json
    res, ref = fit(name)
    assert_matches(res.sphericity, ref["sphericity"], ["effect"])


@pytest.mark.parametrize("name", DESIGNS)
def test_multivariate_tests_match_car(name):
    # expected: car's Pillai / Wilks / Hotelling-Lawley / Roy rows, in <name>.json
    res, ref = fit(name)
    assert_matches(res.multivariate, ref["multivariate"], ["effect", "test"])


def test_maxwell_delaney_table_12_1_published_f():
    res, _ = fit("md_12_1")
    f = res.anova.set_index("effect")["F"]
    # Maxwell & Delaney (2004), ch. 12 worked example on Table 12.1: F values to 2 decimals
    assert f["noise"] == pytest.approx(33.77, abs=0.005)
    assert f["angle"] == pytest.approx(40.72, abs=0.005)
    assert f["angle:noise"] == pytest.approx(45.31, abs=0.005)


def test_obrien_kaiser_published_values():
    res, _ = fit("obk")
    a = res.anova.set_index("effect")
    # afex's documentation (aov_car examples, obk.long, correction = "GG"): 2-decimal values
    assert a.loc["treatment", "F"] == pytest.approx(3.94, abs=0.005)
    assert a.loc["gender", "F"] == pytest.approx(3.66, abs=0.005)
    assert a.loc["phase", "F"] == pytest.approx(16.13, abs=0.005)
    assert a.loc["phase", "df1"] * a.loc["phase", "eps_gg"] == pytest.approx(1.60, abs=0.005)
    assert a.loc["phase", "df2"] * a.loc["phase", "eps_gg"] == pytest.approx(15.99, abs=0.005)


def test_statsmodels_ezanova_values():
    data, _ = load("statsmodels_rm")
    a = rm_anova(data, "DV", "id", within=["A", "B", "D"]).anova.set_index("effect")
    # statsmodels/stats/tests/test_anova_rm.py, "reproduces R ezANOVA"
    expected = {
        "A": 8.7650709,
        "B": 8.4985785,
        "D": 20.5076546,
        "A:B": 0.8457797,
        "A:D": 21.7593382,
        "B:D": 6.2416695,
        "A:B:D": 5.4253359,
    }
    pvals = {
        "A": 0.021087505,
        "B": 0.003833921,
        "D": 0.002704428,
        "A:B": 0.450021759,
        "A:D": 0.002301792,
        "B:D": 0.011536846,
        "A:B:D": 0.018010647,
    }
    for effect, f in expected.items():
        assert a.loc[effect, "F"] == pytest.approx(f, rel=1e-7)
        assert a.loc[effect, "p"] == pytest.approx(pvals[effect], rel=1e-6)


def test_thesis_multivariate_degrees_of_freedom():
    res, _ = fit("profiles43")
    mv = res.multivariate[res.multivariate.test == "Pillai"].set_index("effect")
    # thesis Ch2 Exp2 (43 participants): F(4, 39), F(3, 40), F(12, 31), F(1, 42)
    for effect, dfs in {
        "profile": (4, 39),
        "duration": (3, 40),
        "character": (1, 42),
        "profile:duration:character": (12, 31),
        "profile:character": (4, 39),
        "duration:character": (3, 40),
        "profile:duration": (12, 31),
    }.items():
        assert tuple(mv.loc[effect, ["df1", "df2"]]) == dfs, effect


def test_trials_are_averaged_and_counted():
    data, _ = load("profiles43")
    res = rm_anova(data, "response", "participant", ["profile", "duration", "character"])
    # profiles43 has 3 trials per participant x cell (tests/r/make_fixtures.R)
    assert (res.cells["n_trials"] == 43 * 3).all()
    assert (res.cells["n_participants"] == 43).all()
    assert len(res.cells) == 5 * 4 * 2


def test_participant_missing_a_cell_is_dropped_with_warning():
    data, _ = load("md_12_1")
    holed = data[~((data.id == 3) & (data.angle == "deg4") & (data.noise == "present"))]
    with pytest.warns(UserWarning, match=r"dropped 1 participant\(s\).*: 3"):
        res = rm_anova(holed, "rt", "id", ["angle", "noise"])
    assert res.excluded["participant"].tolist() == [3]
    assert "angle=deg4, noise=present" in res.excluded["reason"].iloc[0]
    complete = rm_anova(data[data.id != 3], "rt", "id", ["angle", "noise"])
    pd.testing.assert_frame_equal(res.anova, complete.anova)


def test_missing_responses_are_ignored_not_averaged_as_zero():
    data, _ = load("md_12_1")
    extra = data.iloc[:5].assign(rt=np.nan)
    res = rm_anova(pd.concat([data, extra]), "rt", "id", ["angle", "noise"])
    ref = rm_anova(data, "rt", "id", ["angle", "noise"])
    pd.testing.assert_frame_equal(res.anova, ref.anova)


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"dv": "nope"}, "`dv` column 'nope'"),
        ({"subject": "who"}, "`subject` column 'who'"),
        ({"within": ["angle", "tilt"]}, "`within` factor 'tilt'"),
        ({"between": "noise", "within": "angle"}, "`between` factor 'noise' varies within"),
        ({"within": ["angle", "angle"]}, "columns used twice"),
        ({"observed": "angle"}, "`observed` factor 'angle'"),
    ],
)
def test_validation_errors_name_the_argument(kwargs, message):
    data, _ = load("md_12_1")
    args = {"dv": "rt", "subject": "id", "within": ["angle", "noise"], **kwargs}
    with pytest.raises(ValueError, match=message):
        rm_anova(data, **args)


def test_non_numeric_dv_and_single_level_factor_are_rejected():
    data, _ = load("md_12_1")
    with pytest.raises(ValueError, match="must be numeric"):
        rm_anova(data.assign(rt=data.rt.astype(str)), "rt", "id", "angle")
    with pytest.raises(ValueError, match="factor 'noise' needs at least two levels"):
        rm_anova(data[data.noise == "absent"], "rt", "id", ["angle", "noise"])


def random_within(seed, n=12, levels=(3, 4)):
    rng = np.random.default_rng(seed)
    grid = pd.MultiIndex.from_product(
        [range(n)] + [[f"{chr(97 + i)}{j}" for j in range(k)] for i, k in enumerate(levels)],
        names=["participant", *"ABDE"[: len(levels)]],
    ).to_frame(index=False)  # "C" upsets patsy
    subj = rng.normal(0, 1, n)[grid.participant]
    grid["response"] = subj + rng.normal(0, 1, len(grid)) + 0.3 * (grid["A"] == "a1")
    return grid


@pytest.mark.parametrize("seed", range(3))
def test_agrees_with_statsmodels_anovarm(seed):
    data = random_within(seed, levels=(2, 3, 4))
    mine = rm_anova(data, "response", "participant", ["A", "B", "D"]).anova.set_index("effect")
    theirs = AnovaRM(data, "response", "participant", within=["A", "B", "D"]).fit().anova_table
    for effect, row in theirs.iterrows():
        assert mine.loc[effect, "F"] == pytest.approx(row["F Value"], rel=1e-9)
        assert mine.loc[effect, "df2"] == row["Den DF"]
        assert mine.loc[effect, "p"] == pytest.approx(row["Pr > F"], rel=1e-7)


@pytest.mark.parametrize("seed", range(3))
def test_agrees_with_pingouin_rm_anova_two_within(seed):
    data = random_within(seed, levels=(3, 4))
    mine = rm_anova(data, "response", "participant", ["A", "B"]).anova
    theirs = pg.rm_anova(
        data,
        dv="response",
        within=["A", "B"],
        subject="participant",
        effsize="ng2",
        correction=True,
    )
    for col_mine, col_pg in [
        ("F", "F"),
        ("p", "p_unc"),
        ("ges", "ng2"),
        ("eps_gg", "eps"),
        ("p_gg", "p_GG_corr"),
        ("SS", "SS"),
    ]:
        np.testing.assert_allclose(mine[col_mine], theirs[col_pg], rtol=1e-7, err_msg=col_mine)


def test_agrees_with_pingouin_mixed_anova_on_its_balanced_dataset():
    data = pg.read_dataset("mixed_anova")  # pingouin's bundled data: 2 groups x 3 times
    mine = rm_anova(data, "Scores", "Subject", "Time", "Group").anova
    theirs = pg.mixed_anova(
        data, dv="Scores", within="Time", between="Group", subject="Subject", effsize="np2"
    )
    for col_mine, col_pg in [("F", "F"), ("p", "p_unc"), ("pes", "np2"), ("SS", "SS")]:
        np.testing.assert_allclose(mine[col_mine], theirs[col_pg], rtol=1e-7, err_msg=col_mine)


def test_pingouin_unbalanced_mixed_within_ss_is_not_type_iii():
    # Known difference, not copied: pingouin weights the Time means by group size when groups
    # are unequal; afex/car (Type III, the fixture) and rm_anova average the groups equally.
    data, ref = load("pingouin_mixed_unbalanced")
    mine = rm_anova(data, "Scores", "Subject", "Time", "Group").anova.set_index("effect")
    theirs = pg.mixed_anova(
        data, dv="Scores", within="Time", between="Group", subject="Subject"
    ).set_index("Source")
    r_time = next(r for r in ref["anova"] if r["effect"] == "Time")
    assert mine.loc["Time", "SS"] == pytest.approx(r_time["SS"], rel=1e-9)
    assert abs(theirs.loc["Time", "SS"] - r_time["SS"]) > 0.1


def test_pingouin_sphericity_on_mixed_data_ignores_groups():
    # Known difference: pg.sphericity pools the groups' raw covariance; car (and rm_anova)
    # use the within-group (error) SSP matrix, which pingouin's own mixed_anova also uses.
    data = pg.read_dataset("mixed_anova")
    mine = rm_anova(data, "Scores", "Subject", "Time", "Group").sphericity.set_index("effect")
    mixed = pg.mixed_anova(
        data, dv="Scores", within="Time", between="Group", subject="Subject", correction=True
    )
    assert mine.loc["Time", "W"] == pytest.approx(mixed["W_spher"].iloc[1], rel=1e-7)
    plain = pg.sphericity(data, dv="Scores", within="Time", subject="Subject")
    assert abs(plain.W - mine.loc["Time", "W"]) > 1e-4


def test_four_within_two_between_has_every_effect():
    res, _ = fit("w4b2")
    # 4 within + 2 between factors: 2^6 - 1 effects, within ones times 4 multivariate tests
    assert len(res.anova) == 63
    assert len(res.multivariate) == 4 * (63 - 3)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert res.anova["F"].notna().all()


def test_observed_factor_changes_ges_as_afex():
    data, _ = load("obk")
    res = rm_anova(
        data, "value", "id", ["phase", "hour"], ["treatment", "gender"], observed="gender"
    )
    # expected: afex::aov_ez(..., observed = "gender"), obk_observed_gender.json; afex's
    # documentation prints the same to 3 decimals (treatment .198, phase .151)
    ref = json.loads((FIXTURES / "obk_observed_gender.json").read_text())
    assert_matches(res.anova[["effect", "ges"]], ref, ["effect"])
    assert res.anova.set_index("effect").loc["phase", "ges"] == pytest.approx(0.151, abs=5e-4)
