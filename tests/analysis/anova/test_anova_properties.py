"""Invariances: row order, level labels and affine rescaling change only what they should."""

import numpy as np
import pandas as pd
from hypothesis import given, settings
from hypothesis import strategies as st
from perceptlab.analysis.anova.posthoc import pairwise
from perceptlab.analysis.anova.repeated_measures import rm_anova

STATS = ["df1", "df2", "SS", "F", "p", "ges", "pes", "eps_gg", "eps_hf", "p_gg", "p_hf"]


def mixed_data(seed: int, n_per_group=(4, 6), a=3, b=2) -> pd.DataFrame:
    rng = np.random.default_rng(seed)
    rows, pid = [], 0
    for g, n in enumerate(n_per_group):
        for _ in range(n):
            base = rng.normal(0, 1)
            for i in range(a):
                for j in range(b):
                    for _trial in range(2):
                        rows.append(
                            (
                                f"p{pid}",
                                f"g{g}",
                                f"a{i}",
                                f"b{j}",
                                base + 0.3 * i * g + rng.normal(0, 1),
                            )
                        )
            pid += 1
    return pd.DataFrame(rows, columns=["participant", "G", "A", "B", "response"])


def fit(data):
    return rm_anova(data, "response", "participant", ["A", "B"], "G")


def assert_same(x, y, cols):
    np.testing.assert_allclose(
        x[cols].to_numpy(float), y[cols].to_numpy(float), rtol=1e-8, atol=1e-12
    )


@settings(max_examples=15, deadline=None)
@given(seed=st.integers(0, 10_000), perm_seed=st.integers(0, 10_000))
def test_row_order_does_not_matter(seed, perm_seed):
    data = mixed_data(seed)
    shuffled = data.sample(frac=1, random_state=perm_seed)
    a, b = fit(data), fit(shuffled)
    assert_same(a.anova, b.anova, STATS)
    assert_same(a.multivariate, b.multivariate, ["statistic", "F", "p"])


@settings(max_examples=15, deadline=None)
@given(
    seed=st.integers(0, 10_000),
    order=st.permutations(["a0", "a1", "a2"]),
    groups=st.permutations(["g0", "g1"]),
)
def test_relabelling_levels_does_not_matter(seed, order, groups):
    data = mixed_data(seed)
    renamed = data.assign(
        A=data.A.map(dict(zip(["a0", "a1", "a2"], [f"z{x}" for x in order], strict=True))),
        G=data.G.map(dict(zip(["g0", "g1"], [f"h{x}" for x in groups], strict=True))),
        participant=data.participant.map(lambda p: f"subject-{p[::-1]}"),
    )
    a, b = fit(data), fit(renamed)
    assert_same(a.anova, b.anova, STATS)
    assert_same(a.sphericity, b.sphericity, ["W", "p"])
    assert_same(a.multivariate, b.multivariate, ["statistic", "F", "p"])


@settings(max_examples=15, deadline=None)
@given(seed=st.integers(0, 10_000), shift=st.floats(-1e3, 1e3), scale=st.floats(0.1, 100))
def test_affine_change_of_response_scale(seed, shift, scale):
    data = mixed_data(seed)
    moved = data.assign(response=data.response * scale + shift)
    a, b = fit(data), fit(moved)
    assert_same(a.anova, b.anova, ["df1", "df2", "F", "p", "ges", "pes", "eps_gg", "eps_hf"])
    np.testing.assert_allclose(b.anova.SS, a.anova.SS * scale**2, rtol=1e-7)
    pa = pairwise(data, within=["A", "B"], between="G", effect="A", adjust="holm")
    pb = pairwise(moved, within=["A", "B"], between="G", effect="A", adjust="holm")
    np.testing.assert_allclose(pb.estimate, pa.estimate * scale, rtol=1e-7, atol=1e-9)
    np.testing.assert_allclose(pb.p_adj, pa.p_adj, rtol=1e-7)


@settings(max_examples=10, deadline=None)
@given(seed=st.integers(0, 10_000))
def test_duplicating_every_trial_changes_nothing_but_counts(seed):
    data = mixed_data(seed)
    a, b = fit(data), fit(pd.concat([data, data]))
    assert_same(a.anova, b.anova, STATS)
    assert (b.cells.n_trials == 2 * a.cells.n_trials).all()
