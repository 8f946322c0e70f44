"""Family-wise adjustments of p-values and confidence intervals, as emmeans computes them."""

from __future__ import annotations

import numpy as np
from perceptlab.analysis._distributions import t_ppf, t_sf
from perceptlab.analysis.anova._studentized_range import studentized_range_isf, studentized_range_sf
from perceptlab.analysis.options import ADJUSTMENTS, P_ADJUSTMENTS


def adjust_family(
    t: np.ndarray, df: np.ndarray, k: int, adjust: str, alpha: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Unadjusted p, adjusted p and CI half-width multipliers for one family of contrasts.

    ``df`` may differ between contrasts (Satterthwaite); each uses its own, as emmeans does.
    ``k`` is the number of means compared (Tukey's studentized range); the family has
    ``m = len(t)`` contrasts.

    * tukey: p = P(q_{k, df} > |t| sqrt 2), half-width q_{1-alpha}(k, df) / sqrt 2 (Tukey-Kramer
      for unequal n or unequal variances).
    * bonferroni: p m (capped at 1), half-width t_{1 - alpha / (2 m)}.
    * holm: step-down Holm p; intervals are Bonferroni's (Holm has none; emmeans does this).
    * sidak: 1 - (1 - p)^m, half-width t_{1 - (1 - (1 - alpha)^(1/m)) / 2}.
    * none: p, half-width t_{1 - alpha / 2}.
    """
    m = len(t)
    with np.errstate(invalid="ignore"):
        p = np.asarray(2 * t_sf(np.abs(t), df))
    if adjust == "tukey":
        with np.errstate(invalid="ignore"):
            p_adj = studentized_range_sf(np.abs(t) * np.sqrt(2), k, df)
            # the quantile is a root search: once per distinct df
            uniq, inverse = np.unique(np.asarray(df, dtype=float), return_inverse=True)
            q = np.array([studentized_range_isf(alpha, k, d) for d in uniq])
            crit = q[inverse] / np.sqrt(2)
        return p, np.clip(p_adj, 0, 1), crit
    if adjust == "sidak":
        level = (1 - alpha) ** (1 / m)
        return p, 1 - (1 - p) ** m, np.asarray(t_ppf(1 - (1 - level) / 2, df))
    if adjust == "none":
        return p, p.copy(), np.asarray(t_ppf(1 - alpha / 2, df))
    crit = np.asarray(t_ppf(1 - alpha / (2 * m), df))
    if adjust not in ("bonferroni", "holm"):
        raise ValueError(f"`adjust` must be one of {ADJUSTMENTS}, not {adjust!r}")
    return p, adjust_p(p, adjust), crit


def adjust_p(p: np.ndarray, adjust: str) -> np.ndarray:
    """Adjusted p-values of one family of ``m = len(p)`` tests.

    holm: step-down, ``max_{j <= i} min(1, (m - j + 1) p_(j))`` in ascending order of p, and
    bonferroni: ``min(1, m p)``, as R's ``p.adjust`` gives them for complete p; sidak (not in
    ``p.adjust``): ``1 - (1 - p)^m``; none: p. Missing p sort last in holm's order and, unlike
    ``p.adjust`` (which leaves them out of m), m counts them, as in :func:`adjust_family`.
    """
    p = np.asarray(p, dtype=float)
    m = len(p)
    if adjust == "none":
        return p.copy()
    if adjust == "bonferroni":
        return np.minimum(1.0, p * m)
    if adjust == "sidak":
        return 1 - (1 - p) ** m
    if adjust != "holm":
        raise ValueError(f"`adjust` must be one of {P_ADJUSTMENTS}, not {adjust!r}")
    order = np.argsort(np.where(np.isnan(p), np.inf, p), kind="stable")
    stepped = np.maximum.accumulate(np.minimum(1.0, p[order] * (m - np.arange(m))))
    out = np.empty(m)
    out[order] = stepped
    return out
