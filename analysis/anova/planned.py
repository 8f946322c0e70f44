"""Planned contrasts of estimated marginal means: polynomial trends and custom weights."""

from __future__ import annotations

import numpy as np
import pandas as pd
from perceptlab.analysis.anova._adjust import adjust_family
from perceptlab.analysis.anova._cells import CellMatrix, build_cells
from perceptlab.analysis.anova._contrasts import poly_weights
from perceptlab.analysis.anova.contrast_spec import ContrastSpec, parse_contrast
from perceptlab.analysis.anova.posthoc import (
    POSTHOC_COLUMNS,
    cell_grid,
    check_options,
    contrast_stats,
)
from perceptlab.analysis.options import (
    CONTRAST_ADJUSTMENTS,
    ContrastAdjustment,
    ErrorModel,
    PosthocModel,
)


def as_spec(contrast) -> ContrastSpec:
    """A :class:`~.contrast_spec.ContrastSpec` from its written form (or itself)."""
    return contrast if isinstance(contrast, ContrastSpec) else parse_contrast(contrast)


def contrast_families(spec: ContrastSpec, levels: dict[str, list]):
    """The EMM factors, and per family (by label, names, weights m x K over their grid).

    The grid is emmeans' for ``~ effect | by``: every combination of effect and by levels,
    the first factor fastest; a family's weights are zero outside its by level combination.
    """
    for f in spec.effect + spec.by:
        if f not in levels:
            raise ValueError(
                f"contrast {spec.label!r}: {f!r} is not one of the factors {list(levels)}"
            )
    factors = list(spec.effect + spec.by)
    grid = cell_grid(factors, levels)
    cells = cell_grid(list(spec.effect), levels)
    if spec.method == "poly":
        weights, names = poly_weights(len(cells), spec.degree)
    else:
        names = [n for n, _ in spec.weights]
        weights = np.array([w for _, w in spec.weights], dtype=float)
        wrong = [n for n, w in spec.weights if len(w) != len(cells)]
        if wrong:
            shown = ", ".join(" ".join(map(str, c)) for c in cells)
            raise ValueError(
                f"contrast {spec.label!r} ({wrong[0]}): give {len(cells)} weights, one per "
                f"level in this order: {shown}"
            )
    n_effect = len(spec.effect)
    families = []
    for key in cell_grid(list(spec.by), levels) if spec.by else [()]:
        idx = [i for i, c in enumerate(grid) if c[n_effect:] == key]
        full = np.zeros((len(names), len(grid)))
        full[:, idx] = weights
        by = ", ".join(f"{f}={v}" for f, v in zip(spec.by, key, strict=True)) or None
        families.append((by, names, full))
    return factors, families


def _check_adjust(adjust: str) -> None:
    if adjust not in CONTRAST_ADJUSTMENTS:
        raise ValueError(
            f"the adjustment of planned contrasts must be one of {CONTRAST_ADJUSTMENTS}, not "
            f"{adjust!r} (Tukey's range test is for pairwise comparisons)"
        )


def _rows(spec, by, names, est, se, df, adjust, alpha, model) -> list[list]:
    with np.errstate(divide="ignore", invalid="ignore"):
        t = est / se
    p, p_adj, crit = adjust_family(t, df, len(names), adjust, alpha)
    return [
        [spec.label, by, name, est[r], se[r], df[r], t[r], p[r], p_adj[r], adjust, model]
        + [est[r] - crit[r] * se[r], est[r] + crit[r] * se[r]]
        for r, name in enumerate(names)
    ]


def contrasts_cells(
    cells: CellMatrix,
    contrast,
    adjust: ContrastAdjustment = "none",
    alpha: float = 0.05,
    model: PosthocModel | None = None,
    error: ErrorModel = "separate",
) -> pd.DataFrame:
    """:func:`planned_contrasts` on a validated :class:`~._cells.CellMatrix`."""
    covariance = check_options("none", model, error, stacklevel=4)
    return _contrasts(cells, contrast, adjust, alpha, covariance)


def _contrasts(cells: CellMatrix, contrast, adjust: str, alpha: float, covariance: str):
    _check_adjust(adjust)
    spec = as_spec(contrast)
    factors, families = contrast_families(spec, cells.levels)
    out = []
    for by, names, weights in families:
        est, se, df = contrast_stats(cells, factors, weights, covariance)
        out += _rows(spec, by, names, est, se, df, adjust, alpha, covariance)
    return pd.DataFrame(out, columns=POSTHOC_COLUMNS)


def mixed_contrasts(result, contrast, adjust: str = "none", alpha: float = 0.05) -> pd.DataFrame:
    """Planned contrasts of a :func:`~.mixed.mixed_model` fit's EMMs (Satterthwaite df), as
    emmeans' ``contrast(emmeans(lmer_fit, ~ A), ...)``; ``model`` is ``"mixed"``."""
    _check_adjust(adjust)
    spec = as_spec(contrast)
    fit = result.fit
    factors, families = contrast_families(spec, fit.coding.levels)
    rows_x, _grid = fit.emm_rows(factors)
    out = []
    for by, names, weights in families:
        lmat = weights @ rows_x
        var_df = [fit.satt.contrast_1d(row) for row in lmat]
        se = np.sqrt([v for v, _ in var_df])
        df = np.array([d for _, d in var_df])
        out += _rows(spec, by, names, lmat @ fit.beta, se, df, adjust, alpha, "mixed")
    return pd.DataFrame(out, columns=POSTHOC_COLUMNS)


def planned_contrasts(
    data: pd.DataFrame,
    dv: str = "response",
    subject: str = "participant",
    within=None,
    between=None,
    contrast=None,
    adjust: ContrastAdjustment = "none",
    alpha: float = 0.05,
    model: PosthocModel | None = None,
    error: ErrorModel = "separate",
) -> pd.DataFrame:
    """Planned contrasts of estimated marginal means: polynomial trends or custom weights.

    Parameters
    ----------
    data : pandas.DataFrame
        Long format, one row per trial (trials are averaged per participant x cell).
    dv, subject, within, between
        As in :func:`~.anova.rm_anova`.
    contrast : str or ContrastSpec
        ``"duration=poly"`` (all trends), ``"duration=poly2"`` (up to quadratic),
        ``"duration|character=poly"`` (within each character), or custom weights per level
        in the design's order, ``"profile=model vs rest:4,-1,-1,-1,-1; AL vs SL:0,1,-1,0,0"``
        (see :mod:`perceptlab.analysis.anova.contrast_spec`).
    adjust : {"none", "bonferroni", "holm", "sidak"}
        Correction within each family (the contrasts of one ``by`` level); emmeans' default
        for polynomial contrasts is "none".
    alpha : float
        1 - confidence level of the (adjusted) intervals.
    model : {"multivariate", "univariate"}, optional
    error : {"separate", "pooled"}
        The error model, as for :func:`~.posthoc.pairwise`: the same for every adjustment
        (``model="pooled"``, deprecated, is ``error="pooled"``).

    Returns
    -------
    pandas.DataFrame
        effect, by, contrast (trend or custom name), estimate, se, df, t, p, p_adj, adjust,
        model, ci_low, ci_high: one row per contrast, as :func:`~.posthoc.pairwise`.

    Notes
    -----
    With m_1..m_k the effect's estimated marginal means (cells of the other factors weighted
    equally) and weights c, the contrast is psi = sum_i c_i m_i, t = psi / SE(psi) on the
    error model's df (see :mod:`perceptlab.analysis.anova._errors`). Polynomial weights are
    emmeans' ``poly.emmc``: integer orthogonal polynomials of equally spaced scores 1..k in
    the levels' order, *whatever the levels' values* (durations 7, 9, 11, 13 get -3, -1, 1,
    3; so would 1, 2, 4, 8). The estimate is on the scale of those integer weights (the
    linear trend of four levels is 3 (m_4 - m_1) + (m_3 - m_2)), as emmeans reports it.

    References
    ----------
    .. [1] Lenth, R. (2024). emmeans: Estimated Marginal Means. R package (``contrast``,
       ``poly.emmc``).
    .. [2] Maxwell, S. E., & Delaney, H. D. (2004). Designing Experiments and Analyzing
       Data (2nd ed.), chapter 4 (planned contrasts) and 6 (trend analysis).

    Examples
    --------
    >>> import numpy as np, pandas as pd
    >>> from perceptlab.analysis import planned_contrasts
    >>> rng = np.random.default_rng(4)
    >>> df = pd.DataFrame([(p, d, rng.normal() + 0.1 * d) for p in range(12)
    ...                    for d in [7, 9, 11, 13]],
    ...                   columns=["participant", "duration", "response"])
    >>> res = planned_contrasts(df, within="duration", contrast="duration=poly")
    >>> res[["contrast", "df"]].values.tolist()
    [['linear', 11.0], ['quadratic', 11.0], ['cubic', 11.0]]
    >>> means = df.groupby("duration").response.mean()  # the linear trend: -3 -1 1 3
    >>> bool(np.isclose(res.estimate[0], np.dot([-3, -1, 1, 3], means)))
    True
    """
    covariance = check_options("none", model, error, stacklevel=4)
    if contrast is None:
        raise ValueError("`contrast` is required, e.g. 'duration=poly'")
    cells = build_cells(data, dv, subject, within, between)
    return _contrasts(cells, contrast, adjust, alpha, covariance)
