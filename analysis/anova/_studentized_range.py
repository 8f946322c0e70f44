"""The studentized range's upper tail and quantile (Tukey's adjustment) by fixed quadrature.

``scipy.stats.studentized_range`` integrates the same double integral adaptively, but its
import (scipy.stats, about 1.4 s of CPU here) was half of a short analysis's start. Here

    P(Q_{k, df} > q) = int_0^inf f_df(s) (1 - W_k(q s)) ds,
    1 - W_k(r) = k int phi(z) [(1 - Phi(z))^(k-1) - (Phi(z + r) - Phi(z))^(k-1)] dz

(Tukey 1953; Lund & Lund 1983), f_df the density of s = sqrt(chi2_df / df), W_k the range's
distribution for k standard normals. The inner difference of powers is written as
``a^(k-1) (1 - (1 - c / a)^(k-1))`` with ``expm1`` and ``log1p``, where ``a = 1 - Phi(z)`` and
``c = a - b = 1 - Phi(z + r)`` come from ``ndtr``, so the tail keeps its relative accuracy however
small it is (``1 - cdf`` would not). Both integrals are Gauss-Legendre sums over panels: the
inner over ``z`` in unit panels where phi is above 1e-16 of its peak, the outer over
``u = log s`` in panels of two of the chi density's widths around its mode, then unit panels
down to where ``q s`` is 1e-7 (below it ``1 - W`` is 1 to within about 1e-7 of the
chi-square probability left there, which ``chdtr`` adds). As scipy does, df of 1e5 or more is
taken as infinite (s = 1). Checked against scipy.stats (rtol 1e-8, atol 1e-11: its own
quadrature's error) in tests/analysis/anova/test_studentized_range.py; a p-value costs a few
milliseconds, a quantile (a root search) some tens.
"""

from __future__ import annotations

from functools import cache

import numpy as np
from scipy import special

_NODES = 20  # Gauss-Legendre nodes per panel
_Z_EDGE = 8.7  # phi(8.7) / phi(0) < 1e-16
_DF_INFINITE = 100_000.0  # scipy.stats.studentized_range's switch to the asymptotic form


@cache
def _legendre() -> tuple[np.ndarray, np.ndarray]:
    from numpy.polynomial.legendre import leggauss

    x, w = leggauss(_NODES)
    return x, w


def _panels(edges: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Nodes and weights of a Gauss-Legendre rule on each interval between ``edges``."""
    x, w = _legendre()
    lo, hi = edges[:-1, None], edges[1:, None]
    half = (hi - lo) / 2
    return (lo + half * (x + 1)).ravel(), (half * w).ravel()


def _range_sf(r: np.ndarray, k: int) -> np.ndarray:
    """1 - W_k(r) for each range ``r`` >= 0: P(range of k standard normals > r)."""
    z, w = _inner_rule()
    zz = z[None, :]
    a = special.ndtr(-zz)  # 1 - Phi(z)
    c = special.ndtr(-(zz + r[:, None]))  # 1 - Phi(z + r), which is a - b
    # a^(k-1) - b^(k-1) with b = a - c, as a^(k-1) (1 - (1 - c / a)^(k-1)): no cancellation
    with np.errstate(divide="ignore", invalid="ignore"):
        diff = -(a ** (k - 1)) * np.expm1((k - 1) * np.log1p(-c / a))
    diff = np.where(a > 0, diff, 0.0)
    phi = np.exp(-z * z / 2) / np.sqrt(2 * np.pi)
    return np.minimum(k * (diff @ (w * phi)), 1.0)


@cache
def _inner_rule() -> tuple[np.ndarray, np.ndarray]:
    """z nodes and weights: unit panels over [-_Z_EDGE, _Z_EDGE], where phi(z) matters (the
    tail, 1 - W, is below 1e-30 for ranges beyond 2 _Z_EDGE, where more would be needed)."""
    return _panels(np.linspace(-_Z_EDGE, _Z_EDGE, int(2 * _Z_EDGE) + 1))


def _log_chi_density(u: np.ndarray, df: float) -> np.ndarray:
    """log of the density of u = log s, s = sqrt(chi2_df / df)."""
    log_c = (df / 2) * np.log(df) - special.gammaln(df / 2) - (df / 2 - 1) * np.log(2)
    return log_c + df * u - df * np.exp(2 * u) / 2


def _sf_one(q: float, k: int, df: float) -> float:
    if not (q > 0):
        return 1.0 if q <= 0 else np.nan
    if np.isinf(q):
        return 0.0
    if df >= _DF_INFINITE:
        return float(_range_sf(np.array([q]), k)[0])
    width = min(1.0, 1 / np.sqrt(2 * df))  # sd of log s near its mode (0)
    # above: where the chi-square tail is below 1e-18 of its mass
    u_hi = 0.5 * np.log(special.chdtri(df, 1e-18) / df) + width
    # below: where q s is 1e-7; 1 - W is 1 there to the precision kept
    u_lo = min(np.log(1e-7 / q), -12 * width)
    # panels of two widths around the mode, unit panels on the left, where the density
    # falls as s^df, down to u_lo
    near = np.arange(-6, 6 + np.ceil(u_hi / (2 * width))) * 2 * width
    near = near[(near > u_lo) & (near < u_hi)]
    far = np.arange(near[0] - 1, u_lo, -1.0) if len(near) else np.array([])
    edges = np.unique(np.concatenate([[u_lo], far, near, [u_hi]]))
    u, w = _panels(edges)
    density = np.exp(_log_chi_density(u, df))
    inside = np.sum(w * density * _range_sf(q * np.exp(u), k))
    below = special.chdtr(df, df * np.exp(2 * u_lo))  # P(s < e^u_lo), where 1 - W = 1
    return float(min(1.0, inside + below))


def studentized_range_sf(q, k: int, df) -> np.ndarray:
    """P(Q_{k, df} > q) for each q and df (broadcast): ``scipy.stats.studentized_range.sf``."""
    q, df = np.broadcast_arrays(np.asarray(q, dtype=float), np.asarray(df, dtype=float))
    pairs = zip(q.ravel(), df.ravel(), strict=True)
    out = np.array([_sf_one(qi, k, di) if di > 0 and k > 1 else np.nan for qi, di in pairs])
    return out.reshape(q.shape)


def studentized_range_isf(p: float, k: int, df: float) -> float:
    """The q with P(Q_{k, df} > q) = p (the 1 - p quantile): the secant (Illinois) method on
    log P(Q > q) - log p, in a bracket from [0, 4] doubled until it holds, to a relative
    1e-13 in q (``scipy.stats.studentized_range.ppf(1 - p, k, df)``)."""
    if not (0 <= p <= 1) or not df > 0 or k < 2:
        return np.nan
    if p in (0, 1):
        return np.inf if p == 0 else 0.0
    target = np.log(p)

    def excess(q: float) -> float:  # > 0 while the tail at q is above p
        return float(np.log(_sf_one(q, k, df)) - target)

    lo, f_lo = 0.0, -target  # the tail at 0 is 1
    hi = 4.0
    f_hi = excess(hi)
    while f_hi > 0:
        lo, f_lo, hi = hi, f_hi, hi * 2
        f_hi = excess(hi)
    side, x = 0, hi
    for _ in range(100):
        x = hi - f_hi * (hi - lo) / (f_hi - f_lo)
        if not lo < x < hi:
            x = (lo + hi) / 2
        fx = excess(x)
        if fx > 0:  # the root is above x
            lo, f_lo = x, fx
            if side == -1:
                f_hi /= 2
            side = -1
        else:
            hi, f_hi = x, fx
            if side == 1:
                f_lo /= 2
            side = 1
        if fx == 0 or hi - lo <= 1e-13 * hi:
            break
    return float(x)
