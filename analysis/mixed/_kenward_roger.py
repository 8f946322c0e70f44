"""Kenward-Roger denominator df and adjusted covariance of the fixed effects (pbkrtest parity).

V = sum_r g_r G_r is linear in the variance parameters g (every random term's variances and
covariances, as ``VarCorr`` lists them, then the residual variance), with G_r = Z_t E_r Z_t'
for term t (E_r = I_levels x the k x k indicator of the parameter's entries) and G = I for the
residual. With S = V^-1, Phi = (X'SX)^-1, P_r = -X'S G_r S X and Q_rs = X'S G_r S G_s S X:

* the REML information I_rs = tr(S G_r S G_s) - 2 tr(Phi Q_rs) + tr(Phi P_r Phi P_s), W = 2 I^-1;
* the adjusted covariance Phi_A = Phi + 2 Phi [sum_rs W_rs (Q_rs - P_r Phi P_s)] Phi;
* for a hypothesis L b = 0 of rank q: Theta = L'(L Phi L')^-1 L,
  A1 = sum_rs W_rs tr(Theta Phi P_r Phi) tr(Theta Phi P_s Phi),
  A2 = sum_rs W_rs tr(Theta Phi P_r Phi Theta Phi P_s Phi), and from them the df m and the
  scaling lambda of F = lambda (Lb)'(L Phi_A L')^-1 (Lb) / q (Kenward & Roger, 1997, eqs. 5-7;
  pbkrtest's ``vcovAdj`` and ``KRmodcomp``, whose formulas these are, term for term).

The products go through S Z_t (n x q_t) so nothing n x n is multiplied by another n x n matrix.

References: Kenward, M. G., & Roger, J. H. (1997). Small sample inference for fixed effects
from restricted maximum likelihood. Biometrics, 53(3), 983-997; Halekoh, U., & Hojsgaard, S.
(2014). A Kenward-Roger approximation and parametric bootstrap methods for tests in linear
mixed models - the R package pbkrtest. J. Stat. Softw., 59(9).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from perceptlab.analysis.mixed._lmm import LinearMixedModel, lower_indices


def _parameters(model: LinearMixedModel, theta: np.ndarray, sigma: float):
    """(g, [(Z block or None for the residual, E or None)]) in pbkrtest's order."""
    out: list[tuple[float, np.ndarray | None, np.ndarray | None]] = []
    at = col = 0
    for term in model.terms:
        t = np.zeros((term.k, term.k))
        t[lower_indices(term.k)] = theta[at : at + term.n_theta]
        at += term.n_theta
        cov = sigma**2 * t @ t.T
        z = model.z[:, col : col + term.k * term.n_levels]
        col += term.k * term.n_levels
        rows, cols = lower_indices(term.k)  # VarCorr's lower triangle, column by column
        for i, j in zip(rows, cols, strict=True):
            e = np.zeros((term.k, term.k))
            e[i, j] = e[j, i] = 1.0
            out.append((cov[i, j], z, np.kron(np.eye(term.n_levels), e)))
    out.append((sigma**2, None, None))
    return np.array([g for g, _, _ in out]), [(z, e) for _, z, e in out]


@dataclass(frozen=True)
class KenwardRoger:
    """What a Kenward-Roger test of any L needs: Phi, Phi_A, the P_r and W."""

    vcov: np.ndarray  # Phi, the REML (X'V^-1X)^-1
    vcov_adj: np.ndarray  # Phi_A
    p_mats: list[np.ndarray]
    w: np.ndarray

    @classmethod
    def at(cls, model: LinearMixedModel, theta: np.ndarray, sigma: float) -> KenwardRoger:
        if not model.reml:
            raise ValueError("Kenward-Roger df need a REML fit (reml=True)")
        _g, parts = _parameters(model, theta, sigma)
        u = model.z @ model.lam(theta)
        inner = np.linalg.solve(u.T @ u + np.eye(u.shape[1]), u.T)
        s = (np.eye(model.n) - u @ inner) / sigma**2  # V^-1 by Woodbury
        x = model.x
        sx = s @ x
        phi = np.linalg.inv(x.T @ sx)
        sb = [s if z is None else s @ z for z, _ in parts]  # S B_r (B = I for the residual)
        bsx = [sx if z is None else z.T @ sx for z, _ in parts]  # B_r' S X

        def c(e, m):  # E_r m, E = I for the residual
            return m if e is None else e @ m

        def bsb(i, j):  # B_i' S B_j
            zi = parts[i][0]
            return sb[j] if zi is None else zi.T @ sb[j]

        n_g = len(parts)
        p_mats = [-(bsx[r].T @ c(parts[r][1], bsx[r])) for r in range(n_g)]
        q_mats, info = {}, np.zeros((n_g, n_g))
        for r in range(n_g):
            er = parts[r][1]
            for t in range(r, n_g):
                et = parts[t][1]
                m_rt = bsb(r, t)
                ce_rt = c(er, m_rt)  # E_r B_r' S B_t
                q_mats[r, t] = bsx[r].T @ c(er, m_rt @ c(et, bsx[t]))
                # tr(S G_r S G_t) = tr(E_r (B_r'SB_t) E_t (B_t'SB_r))
                right = c(et, bsb(t, r))
                ktrace = float(np.sum(ce_rt * right.T))
                info[r, t] = info[t, r] = (
                    ktrace
                    - 2 * float(np.sum(phi * q_mats[r, t]))
                    + float(np.sum((phi @ p_mats[r]) * (p_mats[t] @ phi).T))
                )
        vals = np.linalg.eigvalsh(info)
        w = 2 * (np.linalg.inv(info) if np.min(np.abs(vals)) > 1e-10 else np.linalg.pinv(info))
        u_sum = np.zeros_like(phi)
        for r in range(n_g):
            for t in range(r, n_g):
                term = w[r, t] * (q_mats[r, t] - p_mats[r] @ phi @ p_mats[t])
                u_sum += term if r == t else term + term.T
        adj = phi + 2 * phi @ u_sum @ phi
        return cls(phi, (adj + adj.T) / 2, p_mats, w)

    def _a12(self, lmat: np.ndarray) -> tuple[float, float]:
        theta = lmat.T @ np.linalg.solve(lmat @ self.vcov @ lmat.T, lmat)
        tp = theta @ self.vcov
        us = [tp @ p @ self.vcov for p in self.p_mats]
        a1 = a2 = 0.0
        for r in range(len(us)):
            for t in range(r, len(us)):
                e = 1.0 if r == t else 2.0
                a1 += e * self.w[r, t] * np.trace(us[r]) * np.trace(us[t])
                a2 += e * self.w[r, t] * float(np.sum(us[r] * us[t].T))
        return a1, a2

    def ddf_scaling(self, lmat: np.ndarray) -> tuple[float, float]:
        """Kenward-Roger's df m and F scaling lambda for ``lmat @ beta = 0`` (full row rank)."""
        q = lmat.shape[0]
        a1, a2 = self._a12(lmat)
        b = (a1 + 6 * a2) / (2 * q)
        g = ((q + 1) * a1 - (q + 4) * a2) / ((q + 2) * a2)
        d = 3 * q + 2 * (1 - g)
        c1, c2, c3 = g / d, (q - g) / d, (q + 2 - g) / d
        v0 = 1 + c1 * b
        v0 = 0.0 if abs(v0) < 1e-10 else v0
        v1, v2 = 1 - c2 * b, 1 - c3 * b
        ratio = (1 - a2 / q) / v1 if v1 != 0 else 0.0  # pbkrtest's .divZero
        rho = ratio**2 * v0 / v2 / q
        df2 = 4 + (q + 2) / (q * rho - 1)
        scaling = 1.0 if abs(df2 - 2) < 0.01 else df2 * (1 - a2 / q) / (df2 - 2)
        return float(df2), float(scaling)

    def contrast_1d(self, lvec: np.ndarray) -> tuple[float, float]:
        """Adjusted variance l' Phi_A l and Kenward-Roger df of one contrast (emmeans with
        ``lmer.df = "kenward-roger"``: pbkrtest's ``Lb_ddf``)."""
        return float(lvec @ self.vcov_adj @ lvec), self.ddf_scaling(lvec[None, :])[0]

    def f_test(self, lmat: np.ndarray, beta: np.ndarray) -> tuple[float, int, float]:
        """Scaled F, numerator df and Kenward-Roger df of ``lmat @ beta = 0`` (KRmodcomp)."""
        q = int(np.linalg.matrix_rank(lmat))
        df2, scaling = self.ddf_scaling(lmat)
        lb = lmat @ beta
        wald = float(lb @ np.linalg.solve(lmat @ self.vcov_adj @ lmat.T, lb))
        return scaling * wald / q, q, df2
