"""Multivariate test statistics, Mauchly's test and sphericity epsilons.

The formulas are those of R's ``stats`` (``Pillai``, ``Wilks``, ``HL``, ``Roy``,
``mauchly.test.SSD``) and ``car`` (``GG``, ``HF``), so the numbers print as car
and SPSS print them.
"""

from __future__ import annotations

import numpy as np
from perceptlab.analysis._distributions import chi2_sf
from perceptlab.analysis._distributions import f_sf as _f_tail
from scipy import linalg

MULTIVARIATE_TESTS = ("Pillai", "Wilks", "Hotelling-Lawley", "Roy")


def eigenvalues(ssph: np.ndarray, sspe: np.ndarray) -> np.ndarray:
    """Eigenvalues of E^-1 H (as a symmetric-definite pencil, so they are real)."""
    try:
        vals = linalg.eigh(ssph, sspe, eigvals_only=True)
    except linalg.LinAlgError:
        return np.full(ssph.shape[0], np.nan)
    return np.clip(vals, 0.0, None)[::-1]


def multivariate_tests(eig: np.ndarray, q: int, df_res: float) -> dict[str, tuple]:
    """(statistic, approx F, df1, df2) per test for eigenvalues ``eig`` of E^-1 H.

    ``q`` is the hypothesis df, ``df_res`` the residual df of the multivariate model,
    ``p = len(eig)`` the number of transformed responses.
    """
    p = len(eig)
    s = min(p, q)
    m = 0.5 * (abs(p - q) - 1)
    n = 0.5 * (df_res - p - 1)
    out = {}
    pillai = float(np.sum(eig / (1 + eig)))
    d1, d2 = s * (2 * m + s + 1), s * (2 * n + s + 1)
    out["Pillai"] = (pillai, (d2 / d1 * pillai) / (s - pillai) if s != pillai else np.inf, d1, d2)
    wilks = float(np.prod(1 / (1 + eig)))
    t1 = df_res - 0.5 * (p - q + 1)
    t2 = (p * q - 2) / 4
    t3: float = p**2 + q**2 - 5
    t3 = np.sqrt(((p * q) ** 2 - 4) / t3) if t3 > 0 else 1.0
    w_df2 = t1 * t3 - 2 * t2
    out["Wilks"] = (wilks, ((wilks ** (-1 / t3) - 1) * w_df2) / p / q, p * q, w_df2)
    hl = float(np.sum(eig))
    h_df2 = 2 * (s * n + 1)
    out["Hotelling-Lawley"] = (hl, (h_df2 * hl) / s / s / (2 * m + s + 1), d1, h_df2)
    roy = float(np.max(eig))
    r1 = max(p, q)
    r2 = df_res - r1 + q
    out["Roy"] = (roy, (r2 * roy) / r1, r1, r2)
    return out


def f_sf(f: float, df1: float, df2: float) -> float:
    if not (np.isfinite(f) and df1 > 0 and df2 > 0):
        return np.nan if not np.isinf(f) else 0.0
    return float(_f_tail(f, df1, df2))


def mauchly(sspe: np.ndarray, df: float, n_cells: int) -> tuple[float, float]:
    """Mauchly's W and p (with the second-order chi-square correction of R).

    ``n_cells`` is the number of within cells. R's ``mauchly.test.SSD``, and car which
    copies it, use it in one place of the second-order term (``3 * p``) where the
    number of contrasts would be expected; it is kept so the p-values match car's.
    """
    p = sspe.shape[0]
    if p < 2 or df < p:
        return np.nan, np.nan
    sign, logdet = np.linalg.slogdet(sspe)
    if sign <= 0 or not np.isfinite(logdet):
        # a singular error matrix (no variance, or fewer participants than contrasts):
        # the test is undefined, not a violation
        return np.nan, np.nan
    log_w = logdet - p * np.log(np.trace(sspe) / p)
    rho = 1 - (2 * p**2 + p + 2) / (6 * p * df)
    w2 = (
        (p + 2)
        * (p - 1)
        * (p - 2)
        * (2 * p**3 + 6 * p**2 + 3 * n_cells + 2)
        / (288 * (df * p * rho) ** 2)
    )
    z = -df * rho * log_w
    f = p * (p + 1) / 2 - 1
    pr1 = chi2_sf(z, f)
    pr2 = chi2_sf(z, f + 4)
    return float(np.exp(log_w)), float(pr1 + w2 * (pr2 - pr1))


def epsilons(sspe: np.ndarray, df: float) -> tuple[float, float]:
    """Greenhouse-Geisser and Huynh-Feldt (Lecoutre's correction, uncapped) epsilons."""
    p = sspe.shape[0]
    if p < 2:
        return 1.0, 1.0
    tr = np.trace(sspe)
    if not tr > 0:  # no within variance: undefined
        return np.nan, np.nan
    gg = tr**2 / (p * np.sum(sspe * sspe))  # trace(E @ E) for symmetric E
    denom = p * (df - p * gg)
    hf = ((df + 1) * p * gg - 2) / denom if denom > 0 else np.nan
    # with too few participants Lecoutre's formula leaves [0, inf): undefined, not negative
    return float(gg), float(hf) if hf >= 0 else np.nan
