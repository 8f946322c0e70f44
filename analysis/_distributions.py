"""The tails and quantiles of the t, F and chi-square distributions the tests need, from
:mod:`scipy.special`.

They are the functions :mod:`scipy.stats` itself calls (``t.sf`` is ``stdtr(df, -x)``,
``t.ppf`` is ``stdtrit``, ``f.sf`` is ``fdtrc``, ``chi2.sf`` is ``chdtrc``), so the numbers
are the same to the last bit; what is left out is :mod:`scipy.stats`' import, about 1.4 s of
CPU here, half of a short analysis's former start (bench/README.md, the analysis's start). Like
``scipy.stats``, a parameter out of range (df <= 0 or NaN) gives NaN, and a statistic below
the support of F or chi-square gives a tail of 1, an infinite one 0.

The studentized range (Tukey's adjustment) has no closed form: it is integrated in
:mod:`perceptlab.analysis.anova._studentized_range`.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from scipy import special

__all__ = ["chi2_sf", "f_sf", "t_ppf", "t_sf"]


def _valid(*dfs: Any) -> np.ndarray:
    """True where every df is a number above 0 (``scipy.stats``' check of its shapes)."""
    ok = np.asarray(True)
    for df in dfs:
        with np.errstate(invalid="ignore"):
            ok = ok & (np.asarray(df, dtype=float) > 0)
    return ok


def _out(value: np.ndarray) -> Any:
    """A 0-d result as a float (as ``scipy.stats`` returns it), an array as the array."""
    return value[()] if value.ndim == 0 else value


def t_sf(x: Any, df: Any) -> Any:
    """P(T_df > x): ``scipy.stats.t.sf(x, df)``."""
    x, df = np.broadcast_arrays(np.asarray(x, dtype=float), np.asarray(df, dtype=float))
    with np.errstate(invalid="ignore"):
        out = np.where(_valid(df), special.stdtr(np.where(_valid(df), df, 1.0), -x), np.nan)
    return _out(out)


def t_ppf(q: Any, df: Any) -> Any:
    """The q quantile of T_df: ``scipy.stats.t.ppf(q, df)`` (NaN for q outside [0, 1], the
    support's ends for 0 and 1, as scipy.stats gives them)."""
    q, df = np.broadcast_arrays(np.asarray(q, dtype=float), np.asarray(df, dtype=float))
    with np.errstate(invalid="ignore"):
        ok = _valid(df) & (q > 0) & (q < 1)
        inner = special.stdtrit(np.where(ok, df, 1.0), np.where(ok, q, 0.5))
        ends = np.where(q == 0, -np.inf, np.where(q == 1, np.inf, np.nan))
        out = np.where(ok, inner, np.where(_valid(df), ends, np.nan))
    return _out(out)


def f_sf(f: Any, df1: Any, df2: Any) -> Any:
    """P(F_{df1, df2} > f): ``scipy.stats.f.sf(f, df1, df2)``."""
    f, df1, df2 = np.broadcast_arrays(*(np.asarray(a, dtype=float) for a in (f, df1, df2)))
    ok = _valid(df1, df2)
    with np.errstate(invalid="ignore"):
        tail = special.fdtrc(np.where(ok, df1, 1.0), np.where(ok, df2, 1.0), np.maximum(f, 0))
        out = np.where(ok, np.where(f <= 0, 1.0, np.where(f == np.inf, 0.0, tail)), np.nan)
        out = np.where(np.isnan(f), np.nan, out)
    return _out(out)


def chi2_sf(x: Any, df: Any) -> Any:
    """P(chi2_df > x): ``scipy.stats.chi2.sf(x, df)``."""
    x, df = np.broadcast_arrays(np.asarray(x, dtype=float), np.asarray(df, dtype=float))
    ok = _valid(df)
    with np.errstate(invalid="ignore"):
        tail = special.chdtrc(np.where(ok, df, 1.0), np.maximum(x, 0))
        out = np.where(ok, np.where(x <= 0, 1.0, np.where(x == np.inf, 0.0, tail)), np.nan)
        out = np.where(np.isnan(x), np.nan, out)
    return _out(out)
