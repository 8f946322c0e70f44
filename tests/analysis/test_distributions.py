"""The t, F and chi-square tails of perceptlab.analysis._distributions are scipy.stats' own
numbers, bit for bit, over the statistics and df the tests meet and the edges (df <= 0, NaN,
infinite statistics, a statistic below the support, quantiles at 0 and 1)."""

from __future__ import annotations

import numpy as np
import pytest
from perceptlab.analysis import _distributions as dist
from scipy import stats

STATISTICS = np.array(
    [-np.inf, -50, -3.2, -1, -1e-9, 0, 1e-12, 1e-3, 0.5, 1, 2.5, 7, 31.4, 1e3, 1e8, np.inf, np.nan]
)
DFS = np.array([-1, 0, 1e-3, 0.5, 1, 2, 3.7, 9, 15, 99, 1e3, 1e6, np.inf, np.nan])
PROBABILITIES = np.array([-0.1, 0, 1e-300, 1e-12, 0.001, 0.025, 0.5, 0.975, 1 - 1e-12, 1, 1.5])


def same(mine, theirs) -> None:
    """Equal to the last bit, NaN where scipy gives NaN, with scipy's shape."""
    assert np.shape(mine) == np.shape(theirs)
    np.testing.assert_array_equal(np.asarray(mine), np.asarray(theirs))


def grid(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    x, y = np.meshgrid(a, b, indexing="ij")
    return x.ravel(), y.ravel()


def test_t_tail_is_scipy_stats():
    x, df = grid(STATISTICS, DFS)
    with np.errstate(all="ignore"):
        same(dist.t_sf(x, df), stats.t.sf(x, df))


def test_t_quantile_is_scipy_stats():
    q, df = grid(PROBABILITIES, DFS)
    with np.errstate(all="ignore"):
        same(dist.t_ppf(q, df), stats.t.ppf(q, df))


def test_f_tail_is_scipy_stats():
    f, df1 = grid(STATISTICS, DFS)
    for df2 in DFS:
        with np.errstate(all="ignore"):
            same(dist.f_sf(f, df1, df2), stats.f.sf(f, df1, df2))


def test_chi_square_tail_is_scipy_stats():
    x, df = grid(STATISTICS, DFS)
    with np.errstate(all="ignore"):
        same(dist.chi2_sf(x, df), stats.chi2.sf(x, df))


@pytest.mark.parametrize(
    ("mine", "theirs", "args"),
    [
        (dist.t_sf, stats.t.sf, (2.1, 14)),
        (dist.t_ppf, stats.t.ppf, (0.975, 14)),
        (dist.f_sf, stats.f.sf, (4.2, 2, 28)),
        (dist.chi2_sf, stats.chi2.sf, (3.3, 5)),
    ],
    ids=["t_sf", "t_ppf", "f_sf", "chi2_sf"],
)
def test_a_scalar_in_is_a_float_out(mine, theirs, args):
    value = mine(*args)
    assert isinstance(value, float)
    assert value == theirs(*args)
