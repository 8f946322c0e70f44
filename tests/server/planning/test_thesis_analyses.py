"""The thesis's eight designs, analysed as their YAML declares, on simulated ratings.

Simulated participants get the trials the scheduler gives them (between levels assigned in
turn, as the server does), rate at random on the design's scale, and the data go through the
design's `analysis:` section. Where a test says so, the degrees of freedom are the thesis's
(Ch2: multivariate F as SPSS prints it, e.g. F(4, 39) for 43 participants; Ch3 Exp1 and Ch4
Exp1: the pooled error's F(1, 840) and F(3, 420)); the designs the thesis analysed with
trial-level mixed models (Ch3 Exp2, Ch4 Exp2) get the df of these simulated data, not the
thesis's.
"""

from __future__ import annotations

import random

import pandas as pd
import pytest
from helpers.paths import ROOT
from perceptlab.analysis.report.result import analyze
from perceptlab.server.design.loading import load_design
from perceptlab.server.design.schedule import between_cells, schedule
from perceptlab.server.design.schema import Design
from perceptlab.server.planning.analysis_plan import analysis_call, in_design_order

EXPERIMENTS = ROOT / "experiments"


def simulated(design: Design, seed: int = 1) -> pd.DataFrame:
    rng = random.Random(seed)
    cells = between_cells(design)
    rows = []
    for number in range(design.target_participants):
        if design.scale.type != "likert":  # participants differ in their mean, as real ones do
            span = design.scale.max - design.scale.min
            centre = rng.uniform(design.scale.min + 0.3 * span, design.scale.max - 0.3 * span)
        for trial in schedule(design, seed + number, cells[number % len(cells)]):
            if trial.practice:
                continue
            if design.scale.type == "likert":
                value = rng.randint(1, design.scale.points)
            else:
                value = centre + rng.uniform(-0.3 * span, 0.3 * span)
            rows.append(
                {
                    "participant": number,
                    "stimulus": trial.stimulus,
                    **trial.levels,
                    "response": value,
                }
            )
    return pd.DataFrame(rows)


def run(name: str) -> tuple[Design, dict]:
    design = load_design(EXPERIMENTS / f"{name}.yaml", check_files=False).design
    frame = in_design_order(design, simulated(design))
    return design, analyze(frame, **analysis_call(design.analysis))


def dfs(result: dict, table: str, test: str | None = None) -> dict[str, tuple[float, float]]:
    rows = [r for r in result[table] if test is None or r["test"] == test]
    return {row["effect"]: (row["df1"], row["df2"]) for row in rows}


def test_blink_profiles_gives_the_thesis_multivariate_degrees_of_freedom():
    _, result = run("blink-profiles")
    pillai = dfs(result, "multivariate", "Pillai")
    # Thesis Ch2 Exp2, 43 participants: F(4, 39) profile, F(3, 40) duration,
    # F(12, 31) profile x duration, F(1, 42) character.
    assert pillai["profile"] == (4, 39)
    assert pillai["duration"] == (3, 40)
    assert pillai["profile:duration"] == (12, 31)
    assert pillai["character"] == (1, 42)
    assert dfs(result, "anova")["profile"] == (4, 168)  # univariate: (k - 1, (N - 1)(k - 1))
    # Ch2 §2.3.2: pairwise profiles (5: 10 pairs) and durations (4: 6 pairs), Bonferroni
    assert {row["effect"] for row in result["posthoc"]} == {"profile", "duration"}
    assert len(result["posthoc"]) == 10 + 6
    assert {row["adjust"] for row in result["posthoc"]} == {"bonferroni"}


@pytest.mark.parametrize(
    ("name", "effects", "n"),
    [
        ("blink-closure", {"character": 2, "profile": 2, "blur": 2, "amplitude": 2}, 32),
        ("blink-lower-lid", {"lower_lid": 4}, 20),
        ("smile-video-pretest", {"actor": 2, "smile_type": 2}, 30),
    ],
)
def test_within_designs_give_df_from_their_size(name, effects, n):
    design, result = run(name)
    assert design.target_participants == n
    anova, pillai = dfs(result, "anova"), dfs(result, "multivariate", "Pillai")
    for factor, levels in effects.items():
        k = levels - 1
        assert anova[factor] == (k, (n - 1) * k)
        assert pillai[factor] == (k, n - k)  # e.g. lower lid, 20 participants: F(3, 17)
    assert result["descriptives"]


@pytest.mark.slow
def test_pooled_error_designs_give_the_thesis_degrees_of_freedom():
    # Thesis Ch3 Exp1 (Table 3.1): F(1, 840) for every effect, 57 participants x 16 cells
    _, result = run("smile-linearity-head")
    assert set(dfs(result, "anova").values()) == {(1, 840)}
    assert result["meta"]["error"] == "pooled"
    # Thesis Ch4 Exp1: smile type F(3, 420), head motion F(1, 420), interaction F(3, 420)
    _, result = run("smile-model")
    anova = dfs(result, "anova")
    assert anova["smile_type"] == (3, 420) and anova["head_motion"] == (1, 420)
    assert anova["smile_type:head_motion"] == (3, 420)
    # the Tukey post hocs use the same pooled error (within contrasts: its 420 df)
    assert {(row["model"], row["df"]) for row in result["posthoc"]} == {("pooled", 420)}


@pytest.mark.slow
def test_smile_model_characters_is_a_trial_level_mixed_model_with_a_between_factor():
    _, result = run("smile-model-characters")
    assert result["meta"]["model"] == "mixed" and result["meta"]["random"] == ["participant"]
    assert result["meta"]["n_trials"] == 178 * 24
    anova = dfs(result, "anova")
    # Balanced complete data with a participant intercept: the Satterthwaite df are the
    # split-plot strata's, N - G = 175 for character and (N - G)(24 - 1) = 4025 for the within
    # effects (60/59/59 participants). The thesis's F(1, 4031) and F(11, 4030) come from its
    # own (not fully balanced) data; these simulated data do not reproduce them.
    assert anova["character"][0] == 2
    assert anova["character"][1] == pytest.approx(175, rel=1e-6)
    for effect, df1 in [("smile_type", 1), ("sample", 11), ("smile_type:sample:character", 22)]:
        assert anova[effect][0] == df1
        assert anova[effect][1] == pytest.approx(175 * 23, rel=1e-6)
    tukey = [r for r in result["posthoc"] if r["effect"] == "smile_type" and r["by"] is None]
    assert len(tukey) == 1 and tukey[0]["adjust"] == "tukey" and tukey[0]["model"] == "mixed"
    # Ch4 §4.3.3: model vs ease within each character, the declared simple effect
    within = [r for r in result["posthoc"] if r["by"] is not None]
    assert sorted(r["by"] for r in within) == [f"character={c}" for c in ("CP", "KB", "SD")]


@pytest.mark.slow
def test_smile_linearity_nohead_crosses_participants_and_clips():
    design, result = run("smile-linearity-nohead")
    assert design.target_participants == 61
    assert result["meta"]["random"] == ["participant", "stimulus"]
    assert result["meta"]["n_trials"] == 61 * 48
    anova = dfs(result, "anova")
    assert len(anova) == 15 and {df1 for df1, _ in anova.values()} == {1}
    # The thesis's F(1, 859.9) is not reproduced (its random structure is not stated). The df
    # lie between the clip level's (48 clips - 16 cells = 32) and the participant-intercept
    # model's residual df, 61 x 48 - 61 - 15 = 2852, which they reach when the clips' variance
    # is estimated as zero (ratings here are random across clips). Satterthwaite's df come from
    # a numerical Hessian of the REML deviance, so at that ceiling one may sit a hair above it
    # (2852.0000060 on one machine, 2e-9 relative): the bounds hold to a relative 1e-6.
    for _, df2 in anova.values():
        assert 32 * (1 - 1e-6) <= df2 <= 2852 * (1 + 1e-6)
    assert {r["model"] for r in result["posthoc"]} == {"mixed"}
