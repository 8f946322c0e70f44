"""A linear mixed model fitted as lme4 fits it, with lmerTest's Satterthwaite machinery.

The model is y = X b + Z u + e, u = Lambda(theta) v, v ~ N(0, s2 I), e ~ N(0, s2 I), so
V = s2 (I + U U') with U = Z Lambda. Lambda is block diagonal: per random term and level, the
lower-triangular Cholesky factor T of the term's relative covariance, theta its elements
column by column (lme4's parametrisation). All products go through the q x q matrices
Z'Z, Z'X, Z'y (Woodbury), so the cost does not grow with n^2.

References: Bates, Maechler, Bolker & Walker (2015), Fitting linear mixed-effects models using
lme4, J. Stat. Softw. 67(1), section 3; Kuznetsova, Brockhoff & Christensen (2017), lmerTest
package: tests in linear mixed effects models, J. Stat. Softw. 82(13), section 3.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import linalg, optimize


@dataclass(frozen=True)
class Term:
    """One random term: ``k`` effects (intercept + slopes) per level of a grouping factor."""

    group: str
    names: tuple[str, ...]  # "(Intercept)", then the slope columns
    n_levels: int

    @property
    def k(self) -> int:
        return len(self.names)

    @property
    def n_theta(self) -> int:
        return self.k * (self.k + 1) // 2


@dataclass
class Solution:
    """Everything the deviance and the covariance need at one theta."""

    beta: np.ndarray
    rss: float  # penalised weighted residual SS, r' (I + UU')^-1 r
    ld_l2: float  # log det(U'U + I)
    ld_rx2: float  # log det(X' (I + UU')^-1 X)
    xtwx_inv: np.ndarray


class LinearMixedModel:
    """Dense-in-q, Woodbury-in-n REML/ML fit of y = X b + Z u + e."""

    def __init__(self, y, x, z, terms: list[Term], reml: bool = True):
        self.n, self.p = x.shape
        self.terms, self.reml = terms, reml
        self.offset = float(np.mean(y))  # centring keeps large offsets from cancelling digits
        yc = y - self.offset
        self.x, self.z, self.y = x, z, yc
        self.xtx, self.xty = x.T @ x, x.T @ yc
        self.ztz, self.ztx, self.zty = z.T @ z, z.T @ x, z.T @ yc
        self.q = z.shape[1]
        self.intercept = np.flatnonzero(np.all(x == 1.0, axis=0))
        lower = []
        for term in terms:
            for j in range(term.k):
                lower += [0.0] + [-np.inf] * (term.k - j - 1)  # diagonal >= 0, as lme4
        self.lower = np.array(lower)

    # --- theta -> Lambda ------------------------------------------------------------------
    def lam(self, theta: np.ndarray) -> np.ndarray:
        blocks, at = [], 0
        for term in self.terms:
            t = np.zeros((term.k, term.k))
            t[lower_indices(term.k)] = theta[at : at + term.n_theta]
            at += term.n_theta
            blocks.append(np.kron(np.eye(term.n_levels), t))
        return linalg.block_diag(*blocks)

    def solve(self, theta: np.ndarray) -> Solution:
        lam = self.lam(theta)
        chol = linalg.cholesky(lam.T @ self.ztz @ lam + np.eye(self.q), lower=True)
        cx = linalg.solve_triangular(chol, lam.T @ self.ztx, lower=True)
        cy = linalg.solve_triangular(chol, lam.T @ self.zty, lower=True)
        xtwx = self.xtx - cx.T @ cx
        xtwy = self.xty - cx.T @ cy
        rx = linalg.cholesky(xtwx, lower=True)
        beta = linalg.cho_solve((rx, True), xtwy)
        # r'(I + UU')^-1 r = r'r - |chol^-1 U'r|^2 from the residual itself: the equivalent
        # y'Wy - b'X'Wy cancels digits, and the derivatives below difference the deviance
        resid = self.y - self.x @ beta
        c = linalg.solve_triangular(chol, lam.T @ (self.z.T @ resid), lower=True)
        rss = float(resid @ resid - c @ c)
        beta = beta.copy()
        beta[self.intercept] += self.offset
        return Solution(
            beta,
            max(rss, 0.0),
            2 * float(np.sum(np.log(np.diag(chol)))),
            2 * float(np.sum(np.log(np.diag(rx)))),
            linalg.cho_solve((rx, True), np.eye(self.p)),
        )

    # --- deviances ------------------------------------------------------------------------
    def profiled_deviance(self, theta: np.ndarray) -> float:
        """-2 log (restricted) likelihood with s2 profiled out, as lme4's ``devfun``."""
        try:
            s = self.solve(theta)
        except linalg.LinAlgError:
            return np.inf
        if self.reml:
            dof = self.n - self.p
            return s.ld_l2 + s.ld_rx2 + dof * (1 + np.log(2 * np.pi * s.rss / dof))
        return s.ld_l2 + self.n * (1 + np.log(2 * np.pi * s.rss / self.n))

    def varpar_deviance(self, varpar: np.ndarray) -> float:
        """The deviance at (theta, sigma), not profiled: lmerTest's ``devfun_vp``."""
        theta, sigma2 = varpar[:-1], varpar[-1] ** 2
        s = self.solve(theta)
        dev = s.ld_l2 + s.rss / sigma2 + self.n * np.log(2 * np.pi * sigma2)
        if self.reml:
            dev += s.ld_rx2 - self.p * np.log(2 * np.pi * sigma2)
        return dev

    def vcov_beta(self, varpar: np.ndarray) -> np.ndarray:
        """s2 (X' (I + UU')^-1 X)^-1 at (theta, sigma): lmerTest's ``get_covbeta``."""
        return varpar[-1] ** 2 * self.solve(varpar[:-1]).xtwx_inv

    def sigma(self, theta: np.ndarray) -> float:
        s = self.solve(theta)
        return float(np.sqrt(s.rss / (self.n - self.p if self.reml else self.n)))

    # --- fitting ----------------------------------------------------------------------------
    def fold(self, theta: np.ndarray) -> np.ndarray:
        """theta with each Cholesky column of negative diagonal negated: the same T T'.

        The deviance depends on theta only through Lambda Lambda' (V = s2 (I + Z Lambda
        Lambda' Z')), which a column's sign leaves alone; lme4's bound (diagonal >= 0) picks
        one of the equivalent factors, and this maps any theta to it.
        """
        out, at = theta.copy(), 0
        for term in self.terms:
            t = np.zeros((term.k, term.k))
            t[lower_indices(term.k)] = theta[at : at + term.n_theta]
            t[:, np.diag(t) < 0] *= -1
            out[at : at + term.n_theta] = t[lower_indices(term.k)]
            at += term.n_theta
        return out

    def _bounded(self, start: np.ndarray) -> optimize.OptimizeResult:
        bounds = [(b if np.isfinite(b) else None, None) for b in self.lower]
        return optimize.minimize(
            self.profiled_deviance,
            start,
            method="L-BFGS-B",
            bounds=bounds,
            options={"ftol": 1e-15, "gtol": 1e-9, "maxiter": 2000},
        )

    def fit(self) -> tuple[np.ndarray, bool]:
        """theta minimising the profiled deviance (lme4 starts at the identity too).

        A quasi-Newton search within the bounds, a derivative-free search across them, then
        Newton steps on the coordinates off the boundary: the surface is flat near the
        optimum, and Satterthwaite's df, a ratio of derivatives there, needs the optimum
        itself.
        """
        start = np.array([1.0 if b == 0.0 else 0.0 for b in self.lower])
        best = self._bounded(start)
        theta, dev = best.x, best.fun
        # The quasi-Newton search can stop on the bound though the optimum is inside: its
        # first step from the start goes to the generalised Cauchy point, on the bound when
        # the gradient is steep, and there the deviance, a function of the variance theta^2,
        # is flat to first order, so the (finite-difference) gradient is zero and the
        # search reports convergence. A simplex search leaves such a point, but one held to
        # the bounds cannot: its reflections past the bound are clipped onto it and the
        # simplex collapses. Unbounded, it reflects across (a column of T and its negative
        # give the same deviance) and its result is folded back.
        simplex = optimize.minimize(
            self.profiled_deviance,
            theta,
            method="Nelder-Mead",
            options={
                "xatol": 1e-9,
                "fatol": 1e-12,
                "maxfev": 4000,
                "initial_simplex": _simplex(theta),
            },
        )
        converged = bool(best.success)
        if simplex.fun < dev:
            theta, dev = self.fold(simplex.x), simplex.fun
            # polished within the bounds from there, kept if it holds the gain (at an
            # optimum already, its line search ends "abnormally": the simplex's verdict holds)
            again = self._bounded(np.maximum(theta, self.lower))
            converged = bool(simplex.success or again.success)
            if again.fun <= dev:
                theta, dev = again.x, again.fun
        free = ~(np.isfinite(self.lower) & (theta <= self.lower + 1e-8))
        for _ in range(8):
            if not free.any():
                break
            f = lambda t, theta=theta: self.profiled_deviance(_put(theta, free, t))  # noqa: E731
            grad = gradient(f, theta[free])
            hess = hessian(f, theta[free], d=1e-3)
            try:
                step = np.linalg.solve(hess, grad)
            except np.linalg.LinAlgError:
                break
            trial = _put(theta, free, theta[free] - step)
            trial_dev = self.profiled_deviance(np.maximum(trial, self.lower))
            if not trial_dev <= dev:
                break
            theta, dev = np.maximum(trial, self.lower), trial_dev
            if np.max(np.abs(step)) < 1e-10:
                break
        return theta, converged


def _simplex(x: np.ndarray) -> np.ndarray:
    """A start simplex around x with steps of 0.1 (theta are relative SDs, of order 1)."""
    return np.vstack([x, x + 0.1 * np.eye(len(x))])


def lower_indices(k: int) -> tuple[np.ndarray, np.ndarray]:
    """Rows and columns of a k x k lower triangle, column by column (lme4's theta order)."""
    pairs = [(i, j) for j in range(k) for i in range(j, k)]
    return np.array([i for i, _ in pairs], dtype=int), np.array([j for _, j in pairs], dtype=int)


def _put(base: np.ndarray, mask: np.ndarray, values: np.ndarray) -> np.ndarray:
    out = base.copy()
    out[mask] = values
    return out


# --- derivatives: numDeriv's Richardson extrapolation (r = 4 halvings), as lmerTest uses ------
_ZERO_TOL = np.sqrt(np.finfo(float).eps / 7e-7)


def _steps(x: np.ndarray, d: float) -> np.ndarray:
    return np.abs(d * x) + 1e-4 * (np.abs(x) < _ZERO_TOL)


def _richardson(estimates: list) -> np.ndarray:
    table = [np.asarray(e, dtype=float) for e in estimates]
    for m in range(1, len(table)):
        table = [(4**m * table[k + 1] - table[k]) / (4**m - 1) for k in range(len(table) - 1)]
    return table[0]


def gradient(f, x: np.ndarray, r: int = 4, d: float = 1e-4) -> np.ndarray:
    """Gradient of a scalar f (central differences, Richardson extrapolation)."""
    return np.array([float(g) for g in jacobian(f, x, r, d)])


def jacobian(f, x: np.ndarray, r: int = 4, d: float = 1e-4) -> list[np.ndarray]:
    """d f / d x_i for a (matrix-valued) f, one array per coordinate: numDeriv's
    ``jacobian`` (steps d |x|, halved r times, Richardson-extrapolated)."""
    out = []
    for i, h0 in enumerate(_steps(x, d)):
        est = []
        for k in range(r):
            step = np.zeros_like(x)
            step[i] = h0 / 2**k
            est.append((f(x + step) - f(x - step)) / (2 * step[i]))
        out.append(_richardson(est))
    return out


def hessian(f, x: np.ndarray, r: int = 4, d: float = 0.1) -> np.ndarray:
    """Second derivatives of a scalar f: numDeriv's ``hessian`` (``genD``, steps 0.1 |x|)."""
    n = len(x)
    h0 = _steps(x, d)
    f0 = f(x)
    diag = np.zeros(n)
    for i in range(n):
        est = []
        for k in range(r):
            step = np.zeros(n)
            step[i] = h0[i] / 2**k
            est.append((f(x + step) - 2 * f0 + f(x - step)) / step[i] ** 2)
        diag[i] = float(_richardson(est))
    out = np.diag(diag)
    for i in range(n):
        for j in range(i):
            est = []
            for k in range(r):
                h = h0 / 2**k
                step = np.zeros(n)
                step[i], step[j] = h[i], h[j]
                second = f(x + step) - 2 * f0 + f(x - step)
                est.append((second - diag[i] * h[i] ** 2 - diag[j] * h[j] ** 2) / (2 * h[i] * h[j]))
            out[i, j] = out[j, i] = float(_richardson(est))
    return out


@dataclass(frozen=True)
class Satterthwaite:
    """What lmerTest keeps to compute Satterthwaite's df for any contrast."""

    vcov: np.ndarray  # of beta
    jac: list[np.ndarray]  # d vcov / d varpar
    vcov_varpar: np.ndarray  # 2 H^-1, H the Hessian of the deviance in (theta, sigma)

    @classmethod
    def at(cls, model: LinearMixedModel, varpar: np.ndarray) -> Satterthwaite:
        h = hessian(model.varpar_deviance, varpar)
        vals, vecs = np.linalg.eigh(h)
        pos = vals > 1e-6  # lmerTest's tol: drop null directions (boundary fits)
        h_inv = (vecs[:, pos] / vals[pos]) @ vecs[:, pos].T
        return cls(model.vcov_beta(varpar), jacobian(model.vcov_beta, varpar), 2 * h_inv)

    def contrast_1d(self, lvec: np.ndarray) -> tuple[float, float]:
        """Variance and Satterthwaite df of one contrast ``lvec @ beta``."""
        var = float(lvec @ self.vcov @ lvec)
        grad = np.array([lvec @ j @ lvec for j in self.jac])
        denom = float(grad @ self.vcov_varpar @ grad)
        return var, (2 * var**2 / denom if denom > 0 else np.inf)

    def f_test(self, lmat: np.ndarray, beta: np.ndarray) -> tuple[float, int, float]:
        """F, numerator df and Satterthwaite denominator df of ``lmat @ beta = 0``
        (lmerTest's ``contestMD``: one df per eigen-direction, then combined)."""
        vals, vecs = np.linalg.eigh(lmat @ self.vcov @ lmat.T)
        order = np.argsort(vals)[::-1]
        vals, vecs = vals[order], vecs[:, order]
        pos = vals > max(np.sqrt(np.finfo(float).eps) * vals[0], 0)
        q = int(pos.sum())
        rotated = vecs[:, :q].T @ lmat
        t2 = (rotated @ beta) ** 2 / vals[:q]
        nus = np.array([self.contrast_1d(row)[1] for row in rotated])
        return float(t2.sum() / q), q, _combined_df(nus)


def _combined_df(nu: np.ndarray) -> float:
    """lmerTest's ``get_Fstat_ddf``: the df of a sum of q squared t statistics."""
    if len(nu) == 1:
        return float(nu[0])
    if np.all(np.abs(np.diff(nu)) < 1e-8):
        return float(np.mean(nu))
    if np.any(nu <= 2):
        return 2.0
    e = float(np.sum(nu / (nu - 2)))
    return 2 * e / (e - len(nu))
