"""Binomial maximum likelihood of location-scale psychometric functions (for psychometric).

The parameters are theta = (m, log slope) on the function's axis u (x, or log x for the
Weibull): P = guess + (1 - guess - lapse) * F((u - m) * slope). Fisher scoring with step
halving fits many count vectors at once; L-BFGS-B polishes single fits.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import optimize, special

_EPS = 1e-15  # keeps the weights finite where P is 0 or 1 to machine precision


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


def _polish(model: _Model, theta: np.ndarray, k: np.ndarray, n: np.ndarray) -> np.ndarray:
    """L-BFGS-B from ``theta`` within the bounds; the better of the two points."""

    def objective(theta: np.ndarray) -> tuple[float, np.ndarray]:
        grad, _ = model.score_info(theta, k, n)
        return -float(model.loglik(theta, k, n)), -grad

    res = optimize.minimize(
        objective,
        theta,
        jac=True,
        method="L-BFGS-B",
        bounds=list(zip(model.lo, model.hi, strict=True)),
        options={"ftol": 1e-15, "gtol": 1e-12, "maxiter": 200},
    )
    return res.x if res.fun < objective(theta)[0] else theta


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
            idx = np.flatnonzero(todo)
            cand = np.clip(th[idx] + step[idx], model.lo, model.hi)
            cll = model.loglik(cand, kr[idx], nr[idx])
            ok = cll >= ll[idx]
            new[idx[ok]], new_ll[idx[ok]] = cand[ok], cll[ok]
            todo[idx[ok]] = False
            step[todo] /= 2
            todo &= np.abs(step).max(1) >= 1e-12  # no better point this close: converged
            if not todo.any():
                break
        theta[rows] = new
        # converged: the parameters stopped moving, or the likelihood did (a flat ridge)
        going = (np.abs(new - th).max(1) >= 1e-10) & (new_ll - ll > 1e-11)
        rows, ll = rows[going], new_ll[going]
    return theta
