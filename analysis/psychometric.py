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

from dataclasses import dataclass

import numpy as np
from scipy import optimize, special

FUNCTIONS = ("logistic", "normal", "weibull")
_EPS = 1e-15  # keeps log P finite where P is 0 or 1 to machine precision


def _check(function: str, guess: float, lapse: float) -> None:
    if function not in FUNCTIONS:
        raise ValueError(f"function must be one of {FUNCTIONS}, not {function!r}")
    if not (0 <= guess < 1 and 0 <= lapse < 1 and guess + lapse < 1):
        raise ValueError(
            f"guess ({guess}) and lapse ({lapse}) must be in [0, 1) with guess + lapse < 1"
        )


def _cdf(function: str, z: np.ndarray) -> np.ndarray:
    if function == "logistic":
        return special.expit(z)
    if function == "normal":
        return special.ndtr(z)
    return -np.expm1(-np.exp(np.minimum(z, 700.0)))


def _pdf(function: str, z: np.ndarray) -> np.ndarray:
    if function == "logistic":
        f = special.expit(z)
        return f * (1.0 - f)
    if function == "normal":
        return np.exp(-0.5 * z * z) / np.sqrt(2 * np.pi)
    z = np.minimum(z, 700.0)
    return np.exp(z - np.exp(z))


def _times(count: np.ndarray, log_p: np.ndarray) -> np.ndarray:
    """count * log p, 0 where count is 0 (also where p is 0)."""
    with np.errstate(invalid="ignore"):
        return np.where(count > 0, count * log_p, 0.0)


def _log_cdfs(function: str, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """log F(z) and log(1 - F(z))."""
    if function == "logistic":
        return special.log_expit(z), special.log_expit(-z)
    if function == "normal":
        return special.log_ndtr(z), special.log_ndtr(-z)
    e = np.exp(np.minimum(z, 700.0))
    with np.errstate(divide="ignore"):
        return np.log(-np.expm1(-e)), -e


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
    >>> from perceptlab.analysis.psychometric import psychometric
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


@dataclass(frozen=True)
class _Model:
    """A binomial data set on the fit's axis: distinct u with k yes of n (batched rows)."""

    function: str
    guess: float
    lapse: float
    u: np.ndarray  # (m,)
    lo: np.ndarray  # bounds of (location, log slope)
    hi: np.ndarray

    def loglik(self, theta: np.ndarray, k: np.ndarray, n: np.ndarray) -> np.ndarray:
        """Log-likelihood of parameter rows ``theta`` (B x 2) for count rows k, n (B x m)."""
        log_p, log_q = self.log_probs(theta)
        return (_times(k, log_p) + _times(n - k, log_q)).sum(-1)

    def log_probs(self, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """log P and log(1 - P), exact in the tails (so separated data keep a gradient)."""
        z = (self.u - theta[..., :1]) * np.exp(theta[..., 1:])
        c = 1 - self.guess - self.lapse
        log_f, log_g = _log_cdfs(self.function, z)
        floor_p = np.log(self.guess) if self.guess else -np.inf
        floor_q = np.log(self.lapse) if self.lapse else -np.inf
        return np.logaddexp(floor_p, np.log(c) + log_f), np.logaddexp(floor_q, np.log(c) + log_g)

    def prob(self, theta: np.ndarray) -> np.ndarray:
        z = (self.u - theta[..., :1]) * np.exp(theta[..., 1:])
        p = self.guess + (1 - self.guess - self.lapse) * _cdf(self.function, z)
        return np.clip(p, _EPS, 1 - _EPS)

    def score_info(self, theta, k, n) -> tuple[np.ndarray, np.ndarray]:
        """Gradient (B x 2) and Fisher information (B x 2 x 2) in (location, log slope)."""
        s = np.exp(theta[..., 1:])
        d = self.u - theta[..., :1]
        z = d * s
        p = self.prob(theta)
        dp = (1 - self.guess - self.lapse) * _pdf(self.function, z)
        jac = np.stack([-s * dp, z * dp], axis=-1)  # dP / d(location, log slope)
        v = p * (1 - p)
        grad = np.einsum("...i,...ij->...j", (k - n * p) / v, jac)
        info = np.einsum("...i,...ij,...ik->...jk", n / v, jac, jac)
        return grad, info

    def separated(self, k: np.ndarray, n: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Rows whose yes all lie above their no (ML slope infinite) and the midpoint there."""
        top_no = np.where(n - k > 0, self.u, -np.inf).max(-1)
        low_yes = np.where(k > 0, self.u, np.inf).min(-1)
        return top_no <= low_yes, (top_no + low_yes) / 2

    def start(self, k: np.ndarray, n: np.ndarray) -> np.ndarray:
        """Start values: the best point of a coarse grid over the bounded parameter box."""
        loc = np.linspace(self.lo[0], self.hi[0], 31)
        logs = np.linspace(self.lo[1], self.hi[1], 21)
        grid = np.stack(np.meshgrid(loc, logs, indexing="ij"), -1).reshape(-1, 2)
        log_p, log_q = self.log_probs(grid)  # G x m
        log_p, log_q = np.maximum(log_p, -1e300), np.maximum(log_q, -1e300)  # 0 * -inf
        ll = k @ log_p.T + (n - k) @ log_q.T  # B x G
        return grid[np.argmax(ll, axis=1)]


def _model(function, guess, lapse, u, slope_bounds) -> _Model:
    lo_u, hi_u = float(u.min()), float(u.max())
    span = hi_u - lo_u
    if slope_bounds is None:
        # from nearly flat (F moves 0.01 in z over the data) to a step between two neighbours
        slope_bounds = (0.01 / span, 1000.0 / span)
    lo = np.array([lo_u - span, np.log(slope_bounds[0])])
    hi = np.array([hi_u + span, np.log(slope_bounds[1])])
    return _Model(function, guess, lapse, u, lo, hi)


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
    >>> from perceptlab.analysis.psychometric import fit_psychometric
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
    theta = _estimate_rows(model, k[None], n[None], 100)[0]

    def objective(theta: np.ndarray) -> tuple[float, np.ndarray]:
        grad, _ = model.score_info(theta, k, n)
        return -float(model.loglik(theta, k, n)), -grad

    # Fisher scoring gets close on every function; L-BFGS-B polishes where it can
    res = optimize.minimize(
        objective,
        theta,
        jac=True,
        method="L-BFGS-B",
        bounds=list(zip(model.lo, model.hi, strict=True)),
        options={"ftol": 1e-15, "gtol": 1e-12, "maxiter": 200},
    )
    if res.fun < objective(theta)[0]:
        theta = res.x
    return _result(model, theta[None], k[None], n[None], int(n.sum()))[0]


def _result(model: _Model, theta, k, n, total: int) -> list[dict]:
    tol = 1e-6 * (model.hi - model.lo)
    at_bound = np.any((theta <= model.lo + tol) | (theta >= model.hi - tol), axis=1)
    loc = np.exp(theta[:, 0]) if model.function == "weibull" else theta[:, 0]
    ll = model.loglik(theta, k, n)
    return [
        {
            "threshold": float(t),
            "slope": float(np.exp(ls)),
            "n": total,
            "log_likelihood": float(v),
            "at_bound": bool(b),
        }
        for t, ls, v, b in zip(loc, theta[:, 1], ll, at_bound, strict=True)
    ]


def fit_counts_batch(
    x: np.ndarray,
    k: np.ndarray,
    n: np.ndarray,
    function: str = "logistic",
    guess: float = 0.0,
    lapse: float = 0.0,
    slope_bounds: tuple[float, float] | None = None,
    iterations: int = 100,
    start: tuple[float, float] | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """ML fits of many count vectors over the same distinct x at once (for bootstraps).

    Rows of ``k`` and ``n`` (B x m) are data sets over the distinct values ``x`` (m). Fisher
    scoring with step halving from ``start`` (threshold, slope: for a bootstrap, the fit of
    the original data) or else the grid start, all rows together; the bounds are those of
    the fit of all rows' data (the span of ``x``). Rows with every answer alike, or with
    trials at a single x, give NaN.
    Returns threshold, slope and at_bound arrays (B).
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


def _estimate_rows(
    model: _Model, k: np.ndarray, n: np.ndarray, iterations: int, theta: np.ndarray | None = None
) -> np.ndarray:
    """Fisher scoring with step halving, all rows at once; separated rows go to the bound."""
    theta = model.start(k, n) if theta is None else theta
    sep, mid = model.separated(k, n)
    theta[sep] = np.column_stack([mid[sep], np.full(sep.sum(), model.hi[1])])
    rows = np.flatnonzero(~sep)
    ll = model.loglik(theta[rows], k[rows], n[rows])
    for _ in range(iterations):
        if rows.size == 0:
            break
        th, kr, nr = theta[rows], k[rows], n[rows]
        grad, info = model.score_info(th, kr, nr)
        step = np.linalg.solve(info + 1e-12 * np.eye(2), grad[..., None])[..., 0]
        new, new_ll = th.copy(), ll.copy()
        todo = np.ones(rows.size, bool)
        for _ in range(30):  # halve the step where the likelihood would fall
            cand = np.clip(th + step, model.lo, model.hi)
            cll = model.loglik(cand, kr, nr)
            ok = todo & (cll >= ll - 1e-12)
            new[ok], new_ll[ok] = cand[ok], cll[ok]
            todo &= ~ok
            if not todo.any():
                break
            step[todo] /= 2
        theta[rows] = new
        going = np.abs(new - th).max(1) >= 1e-10
        rows, ll = rows[going], new_ll[going]
    return theta
