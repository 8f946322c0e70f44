"""Pairwise comparisons of estimated marginal means under an explicit error model."""

from __future__ import annotations

from itertools import product

import numpy as np
import pandas as pd
from perceptlab.analysis.anova._adjust import adjust_family
from perceptlab.analysis.anova._cells import CellMatrix, as_list, build_cells
from perceptlab.analysis.anova._errors import comparison_error, error_model
from perceptlab.analysis.options import ADJUSTMENTS, Adjustment, ErrorModel, PosthocModel

POSTHOC_COLUMNS = [
    "effect",
    "by",
    "contrast",
    "estimate",
    "se",
    "df",
    "t",
    "p",
    "p_adj",
    "adjust",
    "model",
    "ci_low",
    "ci_high",
]


def parse_effect(effect, cells: CellMatrix) -> list[str]:
    """``"A:B"`` or ``["A", "B"]`` -> factor list, checked against the cells."""
    factors = effect.split(":") if isinstance(effect, str) else as_list(effect, "effect")
    known = cells.within + cells.between
    for f in factors:
        if f not in known:
            raise ValueError(
                f"`effect` factor {f!r} is not one of the within/between factors {list(known)}"
            )
    if len(set(factors)) != len(factors) or not factors:
        raise ValueError(f"`effect` {effect!r} must name distinct factors")
    return factors


def cell_grid(factors: list[str], levels: dict[str, list]) -> list[tuple]:
    """Level combinations of ``factors`` in emmeans' order (the first factor fastest)."""
    combos = product(*[levels[f] for f in reversed(factors)])
    return [tuple(reversed(c)) for c in combos]


def emm_weights(factors: list[str], cells: CellMatrix) -> tuple[np.ndarray, np.ndarray, list]:
    """Weights over between cells (A, k x G) and within cells (B, k x C) of each EMM.

    Each estimated marginal mean is ``A[i] @ group_means @ B[i]``: the cells matching
    the EMM's levels, all weighted equally (as emmeans does), whatever their n.
    """
    grid = cell_grid(factors, {**cells.within_levels, **cells.between_levels})
    wgrid = (
        np.indices(cells.within_shape).reshape(len(cells.within), -1)
        if cells.within
        else np.zeros((0, 1), dtype=int)
    )
    bgrid = (
        np.indices(cells.between_shape).reshape(len(cells.between), -1)
        if cells.between
        else np.zeros((0, 1), dtype=int)
    )
    a = np.ones((len(grid), bgrid.shape[1]))
    b = np.ones((len(grid), wgrid.shape[1]))
    for i, combo in enumerate(grid):
        for f, level in zip(factors, combo, strict=True):
            if f in cells.within:
                j = cells.within.index(f)
                b[i] *= wgrid[j] == cells.within_levels[f].index(level)
            else:
                j = cells.between.index(f)
                a[i] *= bgrid[j] == cells.between_levels[f].index(level)
    return a / a.sum(1, keepdims=True), b / b.sum(1, keepdims=True), grid


def group_stats(cells: CellMatrix) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
    """Between-cell means (G x C), sizes, pooled within-group SSP matrix and its df."""
    g = cells.group
    n = np.bincount(g, minlength=cells.n_groups).astype(float)
    means = np.zeros((cells.n_groups, cells.y.shape[1]))
    np.add.at(means, g, cells.y)
    means /= n[:, None]
    resid = cells.y - means[g]
    return means, n, resid.T @ resid, cells.n_subjects - cells.n_groups


def families(grid: list[tuple], factors: list[str], simple) -> list[tuple[str, str | None, list]]:
    """(compared factor label, by label, [(i, j), ...]) for every family of comparisons."""
    pairs = [(i, j) for i in range(len(grid)) for j in range(i + 1, len(grid))]
    if simple is False or simple is None:
        return [(":".join(factors), None, pairs)]
    targets = factors if simple is True else as_list(simple, "simple")
    out: list[tuple[str, str | None, list]] = []
    for t in targets:
        if t not in factors or len(factors) < 2:
            raise ValueError(
                f"`simple` factor {t!r} must be one of the effect's factors "
                f"{factors} (and the effect an interaction)"
            )
        k = factors.index(t)
        others = [m for m in range(len(factors)) if m != k]
        groups: dict[tuple, list] = {}
        for i, j in pairs:
            if all(grid[i][m] == grid[j][m] for m in others):
                groups.setdefault(tuple(grid[i][m] for m in others), []).append((i, j))
        for key, fam in groups.items():
            by = ", ".join(f"{factors[m]}={v}" for m, v in zip(others, key, strict=True))
            out.append((t, by, fam))
    return out


def _emm_basis(cells: CellMatrix, factors: list[str], covariance: str):
    """EMM weights, group means and sizes, and the error model of the comparisons."""
    a, b, grid = emm_weights(factors, cells)
    means, n, sspe, df_res = group_stats(cells)
    return a, b, grid, means, n, error_model(cells, covariance, sspe, df_res)


def contrast_stats(
    cells: CellMatrix, factors: list[str], weights: np.ndarray, covariance: str
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Estimate, SE and df of contrasts ``weights`` (m x k) of the effect's k EMMs, under
    the covariance model ``covariance`` (one of ``_errors.ERROR_MODELS``)."""
    a, b, _grid, means, n, errors = _emm_basis(cells, factors, covariance)
    lmat = np.einsum("mk,kg,kc->mgc", weights, a, b)  # each contrast on the group x cell means
    est = np.einsum("mgc,gc->m", lmat, means)
    var, df = errors.variance_df(lmat, n)
    return est, np.sqrt(var), df


def _label(combo: tuple) -> str:
    return " ".join(str(v) for v in combo)


def pairwise(
    data: pd.DataFrame,
    dv: str = "response",
    subject: str = "participant",
    within=None,
    between=None,
    effect=None,
    adjust: Adjustment = "bonferroni",
    simple=False,
    alpha: float = 0.05,
    model: PosthocModel | None = None,
    error: ErrorModel = "separate",
) -> pd.DataFrame:
    """Pairwise comparisons of the estimated marginal means of one effect.

    Parameters
    ----------
    data, dv, subject, within, between
        As in :func:`~.anova.rm_anova` (trials are averaged per participant x cell,
        participants missing a cell are dropped).
    effect : str or list of str
        ``"A"`` for a main effect, ``"A:B"`` for all pairs of the interaction's cells.
    adjust : {"bonferroni", "holm", "tukey", "sidak", "none"}
        Family-wise correction. It changes only the p-values and intervals, never the
        error model (see :mod:`perceptlab.analysis.anova._adjust`).
    simple : bool or str, default False
        With an interaction ``effect``: compare the levels of this factor (``True``: of
        each factor in turn) within each level combination of the others; each such
        family is adjusted separately, as emmeans' ``pairs(emmeans(fit, ~A | B))``.
    alpha : float
        1 - confidence level of the (family-wise adjusted) intervals.
    model : {"multivariate", "univariate"}, optional
        The error model of every comparison, whatever ``adjust`` is (see Notes); default
        multivariate, or univariate under the pooled error. As
        :func:`~perceptlab.analysis.report.result.analyze`'s ``model`` (whose ``"mixed"`` is
        :func:`~perceptlab.analysis.mixed.model.mixed_pairwise`).
    error : {"separate", "pooled"}
        ``"pooled"``: the univariate model with the one pooled within error (see Notes).
        ``model="pooled"`` is the deprecated spelling of ``error="pooled"`` (it warns).

    Returns
    -------
    pandas.DataFrame
        effect (compared factor(s), joined by ":"), by (levels held fixed, for simple
        effects), contrast ("a1 - a2"; interaction cells as "a1 b1 - a2 b2"), estimate,
        se, df, t, p (unadjusted), p_adj, adjust, model (multivariate, univariate, or
        pooled for the univariate model under the pooled error), ci_low, ci_high.

    Notes
    -----
    Marginal means weight the cells of the other factors equally (emmeans' default), not
    by their number of participants. With group means M (G x C), group sizes n_g and a
    contrast written as weights L on M, the estimate is sum(L * M) and its variance
    sum_g L_g' Sigma L_g / n_g, where Sigma is the model's per-participant covariance of
    the within cells:

    * ``multivariate`` (afex's default): Sigma = E / (N - G), the pooled within-group
      covariance; df = N - G. Without between factors a pairwise comparison is the paired
      t-test. emmeans on an afex fit with ``model = "multivariate"``.
    * ``univariate``: Sigma = sum_W MSE_W P_W over the ``aov`` error strata (sphericity
      assumed within each); a contrast spanning strata, such as between groups at one
      within level, combines their errors with Satterthwaite's df. emmeans with
      ``model = "univariate"``.
    * ``error="pooled"`` (univariate): the strata of ``aov(y ~ ... + Error(participant))``:
      the between stratum and one within stratum pooling every within effect's error.

    Tukey's p is P(q_{k,df} > |t| sqrt 2) with k the number of means in the family and each
    contrast's own df; for unequal n or unequal variances this is Tukey-Kramer.

    References
    ----------
    .. [1] Lenth, R. (2024). emmeans: Estimated Marginal Means. R package.
    .. [2] Maxwell, S. E., & Delaney, H. D. (2004). Designing Experiments and Analyzing
       Data (2nd ed.), chapters 11-12 (individual versus pooled error terms).
    .. [3] Kramer, C. Y. (1956). Extension of multiple range tests to group means with
       unequal numbers of replications. Biometrics, 12(3), 307-310.

    Examples
    --------
    >>> import numpy as np, pandas as pd
    >>> from perceptlab.analysis.anova.posthoc import pairwise
    >>> rng = np.random.default_rng(1)
    >>> df = pd.DataFrame([(p, a, rng.normal() + (a == "a3")) for p in range(10)
    ...                    for a in ["a1", "a2", "a3"]], columns=["participant", "A", "response"])
    >>> pairwise(df, within="A", effect="A")["contrast"].tolist()
    ['a1 - a2', 'a1 - a3', 'a2 - a3']
    """
    covariance = check_options(adjust, model, error, stacklevel=4)
    if effect is None:
        raise ValueError("`effect` is required, e.g. 'A' or 'A:B'")
    cells = build_cells(data, dv, subject, within, between)
    return _pairwise(cells, effect, adjust, simple, alpha, covariance)


def check_options(adjust: str, model: str | None, error: str, stacklevel: int = 3) -> str:
    """Raise ValueError naming the allowed values of an unknown ``adjust``, ``model`` or
    ``error``; return the covariance model of the comparisons (``_errors.comparison_error``)."""
    if adjust not in ADJUSTMENTS:
        raise ValueError(f"`adjust` must be one of {ADJUSTMENTS}, not {adjust!r}")
    return comparison_error(model, error, stacklevel + 1)


def pairwise_cells(
    cells: CellMatrix,
    effect,
    adjust: Adjustment = "bonferroni",
    simple=False,
    alpha: float = 0.05,
    model: PosthocModel | None = None,
    error: ErrorModel = "separate",
) -> pd.DataFrame:
    """:func:`pairwise` on an already validated
    :class:`~perceptlab.analysis.anova._cells.CellMatrix`."""
    covariance = check_options(adjust, model, error, stacklevel=4)
    return _pairwise(cells, effect, adjust, simple, alpha, covariance)


def _pairwise(cells: CellMatrix, effect, adjust: str, simple, alpha: float, covariance: str):
    factors = parse_effect(effect, cells)
    grid = cell_grid(factors, {**cells.within_levels, **cells.between_levels})
    rows = []
    for label, by, fam in families(grid, factors, simple):
        i, j = np.array(fam).T
        weights = np.zeros((len(fam), len(grid)))
        weights[np.arange(len(fam)), i] = 1.0
        weights[np.arange(len(fam)), j] = -1.0
        diff, se, df = contrast_stats(cells, factors, weights, covariance)
        with np.errstate(divide="ignore", invalid="ignore"):
            t = diff / se
        k = len(set(i) | set(j))
        p, p_adj, crit = adjust_family(t, df, k, adjust, alpha)
        pos = None if by is None else factors.index(label)
        for r in range(len(fam)):
            x, y = grid[i[r]], grid[j[r]]
            contrast = f"{_label(x)} - {_label(y)}" if pos is None else f"{x[pos]} - {y[pos]}"
            rows.append(
                [
                    label,
                    by,
                    contrast,
                    diff[r],
                    se[r],
                    df[r],
                    t[r],
                    p[r],
                    p_adj[r],
                    adjust,
                    covariance,
                    diff[r] - crit[r] * se[r],
                    diff[r] + crit[r] * se[r],
                ]
            )
    return pd.DataFrame(rows, columns=POSTHOC_COLUMNS)
