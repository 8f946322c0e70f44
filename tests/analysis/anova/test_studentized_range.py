"""The studentized range's tail and quantile (Tukey's adjustment) of
perceptlab.analysis.anova._studentized_range against scipy.stats.studentized_range, which
integrates the same double integral adaptively (absolute error 1e-11), and the edges."""

from __future__ import annotations

import numpy as np
import pytest
from perceptlab.analysis.anova._studentized_range import (
    studentized_range_isf,
    studentized_range_sf,
)
from scipy import stats

KS = [2, 3, 4, 6, 10]
DFS = [1.0, 2.5, 5.0, 9.0, 20.3, 99.0, 1000.0, 1e6]  # 1e6: scipy's df = infinity form
QS = [0.3, 1.0, 2.5, 4.0, 6.0, 9.0, 14.0]


@pytest.mark.parametrize("k", KS)
def test_tail_is_scipy_stats(k):
    q, df = (a.ravel() for a in np.meshgrid(QS, DFS, indexing="ij"))
    mine = studentized_range_sf(q, k, df)
    theirs = stats.studentized_range.sf(q, k, df)
    # scipy's quadrature is good to 1e-11 absolute; relative to 1e-8 in between
    np.testing.assert_allclose(mine, theirs, rtol=1e-8, atol=1e-11)
    assert np.all(np.diff(mine.reshape(len(QS), len(DFS)), axis=0) < 0)  # falls with q


@pytest.mark.parametrize(("k", "df"), [(2, 1.0), (3, 2.2), (3, 12.0), (6, 9.0), (10, 200.0)])
def test_quantile_is_scipy_stats(k, df):
    for alpha in (0.05, 0.01):
        mine = studentized_range_isf(alpha, k, df)
        assert mine == pytest.approx(stats.studentized_range.ppf(1 - alpha, k, df), rel=1e-12)
        assert studentized_range_sf(mine, k, df)[()] == pytest.approx(alpha, rel=1e-11)


def test_a_tail_far_below_1_keeps_its_digits():
    # 1 - cdf would leave only cancellation error here; the tail is integrated directly,
    # so it falls smoothly (each step by a similar factor) past 1e-20
    tails = studentized_range_sf(np.array([20.0, 25.0, 30.0]), 4, 60.0)
    assert np.all(tails > 0) and tails[-1] < 1e-20
    assert np.all(np.diff(np.log(tails)) < 0)


def test_edges():
    assert studentized_range_sf(0.0, 3, 10.0)[()] == 1.0
    assert studentized_range_sf(-1.0, 3, 10.0)[()] == 1.0
    assert studentized_range_sf(np.inf, 3, 10.0)[()] == 0.0
    assert np.isnan(studentized_range_sf(np.nan, 3, 10.0)[()])
    assert np.isnan(studentized_range_sf(2.0, 3, 0.0)[()])
    assert np.isnan(studentized_range_sf(2.0, 3, np.nan)[()])
    assert np.isnan(studentized_range_isf(0.05, 3, -1.0))
    assert studentized_range_isf(0.0, 3, 10.0) == np.inf
    assert studentized_range_isf(1.0, 3, 10.0) == 0.0
