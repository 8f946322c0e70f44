"""Psychometric functions and their maximum-likelihood fit.

A psychometric function gives the probability of a "yes" at stimulus value x:

    P(yes | x) = guess + (1 - guess - lapse) * F(z)

* ``logistic``: z = (x - threshold) * slope, F(z) = 1 / (1 + exp(-z));
* ``normal`` (probit): z as for logistic, F = the standard normal CDF;
* ``weibull``: F = 1 - exp(-(x / threshold) ** slope) (x > 0), i.e. z = slope * (log x -
  log threshold) and F(z) = 1 - exp(-exp(z)), the Gumbel CDF on a log axis.

So every function is ``F((u - m) * slope)`` with u = x, m = threshold (logistic, normal) or
u = log x, m = log threshold (weibull); the fit works in (m, log slope). With guess = lapse = 0
the logistic and normal fits are R's binomial ``glm`` with the logit and probit links
(threshold = -b0 / b1, slope = b1) and the weibull fit the cloglog link on log x
(threshold = exp(-b0 / b1), slope = b1).

References: Wichmann, F. A. & Hill, N. J. (2001). The psychometric function: I. Fitting,
sampling, and goodness of fit. Perception & Psychophysics 63(8), 1293-1313.
"""

from __future__ import annotations

import numpy as np
from perceptlab.analysis.adaptive._binomial_ml import (
    _cdf,
    _estimate_rows,
    _Model,
    _model,
    _polish,
    _result,
)

FUNCTIONS = ("logistic", "normal", "weibull")


def _check(function: str, guess: float, lapse: float) -> None:
    if function not in FUNCTIONS:
        raise ValueError(f"function must be one of {FUNCTIONS}, not {function!r}")
    if not (0 <= guess < 1 and 0 <= lapse < 1 and guess + lapse < 1):
        raise ValueError(
            f"guess ({guess}) and lapse ({lapse}) must be in [0, 1) with guess + lapse < 1"
        )


def _axis(function: str, x: np.ndarray) -> np.ndarray:
    """u: the axis the function is a location-scale family on (log x for weibull)."""
    if function != "weibull":
        return x
    if np.any(x <= 0):
        raise ValueError("the weibull function needs x > 0")
    return np.log(x)


def psychometric(
    x,
    threshold,
    slope,
    function: str = "logistic",
    guess: float = 0.0,
    lapse: float = 0.0,
) -> np.ndarray:
    """Probability of a "yes" at stimulus values ``x``.

    ``P = guess + (1 - guess - lapse) * F(z)`` with z = (x - threshold) * slope and F the
    logistic or standard normal CDF, or (``weibull``) F = 1 - exp(-(x / threshold)^slope).
    Arguments broadcast against each other (numpy rules).

    Parameters
    ----------
    x : array_like
        Stimulus values (> 0 for ``weibull``; P = guess at x <= 0 there).
    threshold, slope : array_like
        Location (the x where F = 0.5; for weibull F = 1 - 1/e) and slope (> 0; per unit of x
        for logistic and normal, the Weibull shape for weibull).
    function : {"logistic", "normal", "weibull"}
    guess, lapse : float
        Lower asymptote and the lapse rate (1 - upper asymptote).

    Returns
    -------
    ndarray
        P(yes | x), broadcast shape.

    References
    ----------
    Wichmann & Hill (2001), Perception & Psychophysics 63(8), 1293-1313, eq. 1.

    Examples
    --------
    >>> from perceptlab.analysis.adaptive.psychometric import psychometric
    >>> psychometric([9.0, 10.0, 11.0], threshold=10.0, slope=2.0).round(4).tolist()
    [0.1192, 0.5, 0.8808]
    >>> float(psychometric(10.0, 10.0, 2.0, guess=0.5, lapse=0.02))
    0.74
    >>> float(psychometric(2.0, 2.0, 3.0, function="weibull").round(4))  # 1 - 1/e
    0.6321
    """
    _check(function, guess, lapse)
    x, threshold, slope = (np.asarray(a, dtype=float) for a in (x, threshold, slope))
    if function == "weibull":
        with np.errstate(divide="ignore", invalid="ignore"):
            r = np.where(x > 0, x, 0.0) / threshold
            f = -np.expm1(-(r**slope))
    else:
        f = _cdf(function, (x - threshold) * slope)
    return guess + (1.0 - guess - lapse) * f


def _counts(x, yes) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    x = np.asarray(x, dtype=float).ravel()
    yes = np.asarray(yes, dtype=float).ravel()
    if x.shape != yes.shape:
        raise ValueError(f"x ({x.size}) and yes ({yes.size}) differ in length")
    if x.size == 0:
        raise ValueError("no trials: the psychometric function cannot be fitted")
    if not np.all(np.isfinite(x)) or not np.all(np.isin(yes, (0.0, 1.0))):
        raise ValueError("x must be finite and yes 0/1 (or booleans)")
    ux, inv = np.unique(x, return_inverse=True)
    return ux, np.bincount(inv, weights=yes, minlength=ux.size), np.bincount(inv, minlength=ux.size)


def _degenerate(x: np.ndarray, k: np.ndarray, n: np.ndarray) -> str | None:
    if k.sum() == 0 or k.sum() == n.sum():
        which = "no" if k.sum() == 0 else "yes"
        return f"every answer is {which!r}: the ML threshold does not exist (it runs off the data)"
    if x.size < 2:
        return "every trial has the same x: threshold and slope are not identified"
    return None


def fit_psychometric(
    x,
    yes,
    function: str = "logistic",
    guess: float = 0.0,
    lapse: float = 0.0,
    slope_bounds: tuple[float, float] | None = None,
) -> dict:
    """Maximum-likelihood threshold and slope of a psychometric function.

    Maximises ``sum_i k_i log P(x_i) + (n_i - k_i) log(1 - P(x_i))`` (P as in
    :func:`psychometric`, guess and lapse fixed) over the threshold and the log slope within
    bounds: Fisher scoring with step halving from the best point of a coarse grid over the
    bounded box, polished by scipy's L-BFGS-B.

    The bounds keep the estimate finite where the ML estimate is infinite (answers perfectly
    separated by x: slope -> infinity; answers falling with x: slope -> 0): the threshold stays
    within one data span (on the function's axis: log x for weibull) of the data, the slope in
    ``slope_bounds`` (default 0.01 / span to 1000 / span). Such an estimate is returned with
    ``at_bound`` True. Where no estimate exists at all (no trials, every answer alike, a single
    x) a ValueError says so.

    Parameters
    ----------
    x : array_like
        Stimulus value of each trial.
    yes : array_like of bool or 0/1
        The answer of each trial.
    function : {"logistic", "normal", "weibull"}
    guess, lapse : float
        Fixed lower asymptote and lapse rate.
    slope_bounds : (float, float), optional
        Bounds of the slope (per unit of x; for weibull the shape, per unit of log x).

    Returns
    -------
    dict
        ``threshold``, ``slope``, ``n`` (trials), ``log_likelihood``, ``at_bound`` (bool).

    References
    ----------
    Wichmann & Hill (2001), Perception & Psychophysics 63(8), 1293-1313 (maximum likelihood
    with fixed or constrained guess and lapse rates).

    Examples
    --------
    >>> from perceptlab.analysis.adaptive.psychometric import fit_psychometric
    >>> x = [8, 8, 8, 9, 9, 9, 10, 10, 10, 11, 11, 11]
    >>> yes = [0, 0, 0, 0, 0, 1, 0, 1, 1, 1, 1, 1]
    >>> fit = fit_psychometric(x, yes)
    >>> round(fit["threshold"], 4), round(fit["slope"], 4), fit["n"], fit["at_bound"]
    (9.5, 2.2976, 12, False)
    >>> fit_psychometric([8, 9], [1, 1])
    Traceback (most recent call last):
    ...
    ValueError: every answer is 'yes': the ML threshold does not exist (it runs off the data)
    """
    _check(function, guess, lapse)
    ux, k, n = _counts(x, yes)
    problem = _degenerate(ux, k, n)
    if problem:
        raise ValueError(problem)
    model = _model(function, guess, lapse, _axis(function, ux), slope_bounds)
    theta = _polish(model, _estimate_rows(model, k[None], n[None], 100)[0], k, n)
    return _result(model, theta[None], k[None], n[None], int(n.sum()))[0]


def fit_counts_batch(
    x: np.ndarray,
    k: np.ndarray,
    n: np.ndarray,
    function: str = "logistic",
    guess: float = 0.0,
    lapse: float = 0.0,
    slope_bounds: tuple[float, float] | None = None,
    iterations: int = 30,
    start: tuple[float, float] | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """ML fits of many data sets over the same distinct x at once (for bootstraps).

    Each row of ``k`` and ``n`` is one data set: k yes of n trials at each of the distinct
    values ``x``. Fisher scoring with step halving fits every row together, from ``start``
    (for a bootstrap: the fit of the original data) or else the best point of the coarse
    grid of :func:`fit_psychometric`, ``iterations`` at most: a row still creeping along a
    flat ridge then (towards an infinite slope) stays where it is. Over 20 simulated 40-trial
    runs with 1000 resamples each (lapse 0.02), 30 rather than 300 iterations moved the 2.5
    and 97.5 % threshold percentiles by at most 0.008 (CI widths about 1) and the upper
    slope percentile by up to 26 % (down: those resamples head for an infinite slope).

    Parameters
    ----------
    x : array_like, shape (m,)
        The distinct stimulus values; the bounds are those of a fit of data at all of them.
    k, n : array_like, shape (B, m)
        Yes counts and trial counts per row and value.
    function, guess, lapse, slope_bounds
        As for :func:`fit_psychometric`.
    iterations : int
        Scoring iterations at most.
    start : (float, float), optional
        Threshold and slope to start every row from.

    Returns
    -------
    threshold, slope, at_bound : ndarray, shape (B,)
        NaN for rows with every answer alike or with trials at a single x.

    Examples
    --------
    >>> from perceptlab.analysis.adaptive.psychometric import fit_counts_batch
    >>> t, s, at_bound = fit_counts_batch([8, 9, 10, 11], [[0, 1, 2, 3], [0, 0, 3, 3],
    ...                                   [3, 3, 3, 3]], [[3, 3, 3, 3]] * 3)
    >>> t.round(3).tolist(), s.round(3).tolist(), at_bound.tolist()
    ([9.5, 9.5, nan], [2.298, 333.333, nan], [False, True, False])
    """
    _check(function, guess, lapse)
    x = np.asarray(x, dtype=float)
    k, n = np.atleast_2d(k).astype(float), np.atleast_2d(n).astype(float)
    used = n.sum(0) > 0
    if used.sum() < 2:
        raise ValueError("every trial has the same x: threshold and slope are not identified")
    model = _model(function, guess, lapse, _axis(function, x[used]), slope_bounds)
    model = _Model(function, guess, lapse, _axis(function, x), model.lo, model.hi)
    bad = (k.sum(1) == 0) | (k.sum(1) == n.sum(1)) | ((n > 0).sum(1) < 2)
    if start is not None:
        loc = np.log(start[0]) if function == "weibull" else start[0]
        first = np.clip([loc, np.log(start[1])], model.lo, model.hi)
        theta = _estimate_rows(model, k, n, iterations, np.tile(first, (len(k), 1)))
    else:
        theta = _estimate_rows(model, k, n, iterations)
    fits = _result(model, theta, k, n, 0)
    t = np.array([f["threshold"] for f in fits])
    s = np.array([f["slope"] for f in fits])
    t[bad], s[bad] = np.nan, np.nan
    return t, s, np.array([f["at_bound"] for f in fits]) & ~bad
