"""The thesis's design shapes (Trutoiu 2014, Ch2-Ch4: factors, levels and N) on simulated
ratings: the df of the separate-error ANOVA and the multivariate tests, which follow from
each shape's size.

Only Ch2's (e.g. F(4, 39) for 43 participants) are df the thesis reports. For Ch3 Exp1 and
Ch4 Exp1 it reports the pooled error's (tests/analysis/anova/test_pooled.py), for Ch3 Exp2 and
Ch4 Exp2 trial-level mixed models' (tests/server/planning/test_thesis_analyses.py); the df below
for those
shapes are this model's, not the thesis's.
"""

from itertools import product

import numpy as np
import pandas as pd
import pytest
from perceptlab.analysis.report.result import analyze


def simulate(n, within: dict, between: dict | None = None, trials=2, seed=0):
    rng = np.random.default_rng(seed)
    between = between or {}
    groups = list(product(*between.values())) or [()]
    cells = list(product(*within.values()))
    rows = []
    for p in range(n):
        group = groups[p % len(groups)]
        base = rng.normal(4, 1)
        for cell in cells:
            for _ in range(trials):
                rows.append((f"p{p:03d}", *group, *cell, base + rng.normal()))
    return pd.DataFrame(rows, columns=["participant", *between, *within, "response"])


def lv(name, k):
    return [f"{name}{i}" for i in range(k)]


# (design, N, within, between, {effect: (univariate df), ...}, {effect: multivariate df})
THESIS = [
    (
        "blink-closure Ch2 Exp1",
        32,
        {
            "character": lv("c", 2),
            "profile": lv("p", 2),
            "blur": lv("b", 2),
            "amplitude": lv("a", 2),
        },
        {},
        {"character": (1, 31), "blur:amplitude": (1, 31)},
        {"character": (1, 31)},
    ),
    (
        "blink-lower-lid Ch2 Exp3",
        20,
        {"lid": lv("l", 4)},
        {},  # thesis: F(3, 17) = 1.28
        {"lid": (3, 57)},
        {"lid": (3, 17)},
    ),
    (
        "smile-video-pretest Ch3",
        30,
        {"video": lv("v", 12)},
        {},
        {"video": (11, 319)},
        {"video": (11, 19)},
    ),
    (
        "smile-linearity-head Ch3 Exp1",
        57,
        {"space": lv("s", 2), "time": lv("t", 2), "smile": lv("m", 2), "character": lv("c", 2)},
        {},
        {"space:time": (1, 56)},
        {"space:time:smile:character": (1, 56)},
    ),
    (
        "smile-linearity-nohead Ch3 Exp2",
        61,
        {"space": lv("s", 2), "time": lv("t", 2), "smile": lv("m", 2), "character": lv("c", 2)},
        {},
        {"space": (1, 60)},
        {"space": (1, 60)},
    ),
    (
        "smile-model Ch4 Exp1",
        61,
        {"smile": lv("m", 4), "head": lv("h", 2)},
        {},
        {"smile": (3, 180), "smile:head": (3, 180)},
        {"smile": (3, 58)},
    ),
    (
        "smile-model-characters Ch4 Exp2",
        178,
        {"smile": lv("m", 2), "sample": lv("s", 12)},
        {"character": ["SD", "KB", "CP"]},
        {"character": (2, 175), "smile": (1, 175), "character:sample": (22, 1925)},
        {"sample": (11, 165), "character:smile": (2, 175)},
    ),
]


@pytest.mark.parametrize("name, n, within, between, uni, multi", THESIS, ids=[t[0] for t in THESIS])
def test_thesis_design_degrees_of_freedom(name, n, within, between, uni, multi):
    data = simulate(n, within, between, trials=1 if n > 100 else 2)
    res = analyze(
        data,
        within=list(within),
        between=list(between),
        posthoc=[list(within)[0]],
        adjust="tukey" if "Ch2" not in name else "bonferroni",
    )
    anova = {r["effect"]: (r["df1"], r["df2"]) for r in res["anova"]}
    for effect, dfs in uni.items():
        assert anova[effect] == dfs, (effect, anova[effect])
    mv = {r["effect"]: (r["df1"], r["df2"]) for r in res["multivariate"] if r["test"] == "Pillai"}
    for effect, dfs in multi.items():
        assert mv[effect] == dfs, (effect, mv[effect])
    assert res["posthoc"] and res["meta"]["n_participants"] == n
