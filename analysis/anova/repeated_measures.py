"""Repeated-measures and mixed ANOVA for any number of within and between factors."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd
from perceptlab.analysis.anova._cells import CellMatrix, as_list, build_cells, effect_name, terms
from perceptlab.analysis.anova._contrasts import between_matrix, within_matrix
from perceptlab.analysis.anova._multivariate import (
    MULTIVARIATE_TESTS,
    eigenvalues,
    epsilons,
    f_sf,
    mauchly,
    multivariate_tests,
)
from perceptlab.analysis.options import ERRORS

ANOVA_COLUMNS = [
    "effect",
    "df1",
    "df2",
    "SS",
    "SSE",
    "MSE",
    "F",
    "p",
    "ges",
    "pes",
    "eps_gg",
    "eps_hf",
    "p_gg",
    "p_hf",
]


@dataclass(frozen=True)
class RMAnova:
    """Result of :func:`rm_anova`; every field is a tidy DataFrame.

    anova : one row per effect, columns ``ANOVA_COLUMNS``.
    sphericity : Mauchly's test (effect, W, p) for within effects with more than one df.
    multivariate : effect, test, statistic, F, df1, df2, p for every effect with a
        within factor (four rows each: Pillai, Wilks, Hotelling-Lawley, Roy).
    cells : participants and trials per between x within cell (trials are averaged
        per participant and cell before the analysis).
    excluded : participants dropped for a missing within cell, with the reason.
    """

    anova: pd.DataFrame
    sphericity: pd.DataFrame
    multivariate: pd.DataFrame
    cells: pd.DataFrame
    excluded: pd.DataFrame


@dataclass(frozen=True)
class Stratum:
    """One effect: between term x within term, with its SSP matrices."""

    between: tuple[str, ...]
    within: tuple[str, ...]
    ssph: np.ndarray
    sspe: np.ndarray
    df_hyp: int
    df_res: int

    @property
    def name(self) -> str:
        return effect_name(self.between + self.within)


def fit_strata(cells: CellMatrix) -> list[Stratum]:
    """SSP matrices of every effect by the multivariate (transformed-scores) approach.

    The between model (intercept + sum-to-zero coded terms) is fitted once to all
    cell means; each within term transforms the hypothesis and error SSP matrices by
    its orthonormal Kronecker contrasts, and each between term's Type III hypothesis
    matrix is the Wald form of its coefficients.
    """
    bterms = terms(cells.between)
    positions = [tuple(cells.between.index(f) for f in t) for t in bterms]
    x, cols = between_matrix(cells.between_codes, cells.between_shape, positions)
    xtx_inv = np.linalg.inv(x.T @ x)
    # Centring changes only the intercept, which no reported effect tests, and keeps a large
    # common offset in the ratings from cancelling digits in the within contrasts.
    y = cells.y - cells.y.mean()
    coef = xtx_inv @ (x.T @ y)
    resid = y - x @ coef
    error = resid.T @ resid
    df_res = cells.n_subjects - x.shape[1]
    hyps = []
    for idx in cols:
        b = coef[idx]
        hyps.append(b.T @ np.linalg.solve(xtx_inv[np.ix_(idx, idx)], b))
    out = []
    for wterm in [(), *terms(cells.within)]:
        m = within_matrix(cells.within_shape, [f in wterm for f in cells.within])
        sspe = m.T @ error @ m
        for bterm, idx, hyp in zip([(), *bterms], cols, hyps, strict=True):
            out.append(Stratum(bterm, wterm, m.T @ hyp @ m, sspe, len(idx), df_res))
    return out


def pooled_error(strata: list[Stratum]) -> tuple[float, int]:
    """Error SS and df of the one within stratum of ``aov(y ~ ... + Error(participant))``:
    the sum over the within terms of their error SS and df."""
    within = [s for s in strata if s.within and not s.between]
    return (
        float(sum(np.trace(s.sspe) for s in within)),
        int(sum(s.df_res * s.sspe.shape[0] for s in within)),
    )


def _anova_row(s: Stratum, ges_denominator: float, pooled: tuple[float, int] | None) -> dict:
    q = s.sspe.shape[0]
    ss, sse = float(np.trace(s.ssph)), float(np.trace(s.sspe))
    df1, df2 = s.df_hyp * q, s.df_res * q
    if pooled is not None and s.within:
        sse, df2 = pooled
    # rounding can leave an error SS of -1e-17 where there is no variance: it is 0
    scale = max(abs(ss), abs(sse), 1e-300)
    sse = 0.0 if sse < 1e-12 * scale else sse
    f = (ss / df1) / (sse / df2) if sse > 0 else np.nan
    row = {
        "effect": s.name,
        "df1": df1,
        "df2": df2,
        "SS": ss,
        "SSE": sse,
        "MSE": sse / df2,
        "F": f,
        "p": f_sf(f, df1, df2),
        "ges": ss / (ss + ges_denominator) if ss + ges_denominator > 0 else np.nan,
        "pes": ss / (ss + sse) if ss + sse > 0 else np.nan,
    }
    if s.within and pooled is None:
        gg, hf = epsilons(s.sspe, s.df_res)
        row.update(
            eps_gg=gg,
            eps_hf=hf,
            p_gg=f_sf(f, df1 * gg, df2 * gg),
            p_hf=f_sf(f, df1 * min(1.0, hf), df2 * min(1.0, hf)),
        )
    else:
        row.update(eps_gg=np.nan, eps_hf=np.nan, p_gg=np.nan, p_hf=np.nan)
    return row


def _ges_denominators(strata: list[Stratum], observed: list[str]) -> dict[str, float]:
    """Olejnik & Algina's generalized eta squared denominators, as afex computes them."""
    err_total = sum(float(np.trace(s.sspe)) for s in strata if not s.between)
    obs_ss = {
        s.name: float(np.trace(s.ssph))
        for s in strata
        if (s.between or s.within) and set(observed) & set(s.between)
    }
    total_obs = sum(obs_ss.values())
    return {s.name: err_total + total_obs - obs_ss.get(s.name, 0.0) for s in strata}


def _multivariate_rows(s: Stratum) -> list[dict]:
    eig = eigenvalues(s.ssph, s.sspe)
    if not np.isfinite(eig).all() or s.df_res < s.sspe.shape[0]:
        return [
            {
                "effect": s.name,
                "test": t,
                "statistic": np.nan,
                "F": np.nan,
                "df1": np.nan,
                "df2": np.nan,
                "p": np.nan,
            }
            for t in MULTIVARIATE_TESTS
        ]
    tests = multivariate_tests(eig, s.df_hyp, s.df_res)
    return [
        {
            "effect": s.name,
            "test": t,
            "statistic": stat,
            "F": f,
            "df1": d1,
            "df2": d2,
            "p": f_sf(f, d1, d2),
        }
        for t, (stat, f, d1, d2) in tests.items()
    ]


def cell_table(cells: CellMatrix) -> pd.DataFrame:
    """Participants and trials per between x within cell."""
    grid = (
        pd.MultiIndex.from_product(
            [cells.between_levels[f] for f in cells.between]
            + [cells.within_levels[f] for f in cells.within],
            names=[*cells.between, *cells.within],
        )
        if cells.between or cells.within
        else None
    )
    counts = np.zeros((cells.n_groups, cells.counts.shape[1]))
    subj = np.zeros_like(counts)
    np.add.at(counts, cells.group, cells.counts)
    np.add.at(subj, cells.group, 1)
    frame = pd.DataFrame(
        {"n_participants": subj.ravel().astype(int), "n_trials": counts.ravel().astype(int)},
        index=grid,
    )
    return frame.reset_index() if grid is not None else frame


def rm_anova(
    data: pd.DataFrame,
    dv: str = "response",
    subject: str = "participant",
    within=None,
    between=None,
    observed=None,
    error: str = "separate",
) -> RMAnova:
    """Repeated-measures / mixed ANOVA with sphericity and multivariate tests.

    Parameters
    ----------
    data : pandas.DataFrame
        Long-format data, one row per trial (or per participant x cell).
    dv : str
        Numeric response column. Rows where it is missing are ignored.
    subject : str
        Participant identifier column.
    within, between : str or list of str, optional
        Within-participant and between-participant factors (any number of each).
    observed : str or list of str, optional
        Between factors that are measured rather than manipulated; they change the
        denominator of the generalized eta squared (Olejnik & Algina, 2003).
    error : {"separate", "pooled"}
        ``"separate"`` (default): each within effect against its own participant x effect
        error, as afex and car. ``"pooled"``: every within effect against one error, the
        participant x cell residual pooled over the within terms (R's
        ``aov(y ~ A*B + Error(participant))`` on the cell means; SAS/SPSS "univariate"
        tables with one error term). It assumes sphericity of all within cells at once, so
        no epsilons are given; between effects keep the between-participant error.

    Returns
    -------
    RMAnova
        ``anova`` has columns effect, df1, df2, SS, SSE (error SS), MSE, F, p, ges,
        pes, eps_gg, eps_hf, p_gg, p_hf; see :class:`RMAnova` for the other tables.

    Notes
    -----
    Trials are averaged per participant x within cell (``cells`` reports the counts);
    a participant missing any within cell is dropped with a warning naming them
    (use :func:`perceptlab.analysis.mixed.model.mixed_model` for such data).

    Let Y be the participants x cells matrix, X the between model matrix (intercept
    and sum-to-zero coded terms, all interactions) and, for a within effect W,
    M_W the Kronecker product of orthonormal contrasts (factors in W) and
    normalised averages (the others). With B = (X'X)^-1 X'Y and E = (Y-XB)'(Y-XB),
    the Type III hypothesis matrix of between term T (coefficient rows L) is
    H_T = B_L' [(X'X)^-1]_LL^-1 B_L; effect T x W has SSPH = M_W' H_T M_W and
    SSPE = M_W' E M_W. Then SS = tr(SSPH), SSE = tr(SSPE), df1 = df_T q,
    df2 = (N - rank X) q with q = ncol(M_W), F = (SS/df1)/(SSE/df2),
    pes = SS/(SS+SSE), ges = SS/(SS + sum of the SSE of all strata, including the
    between-participant one) plus, with ``observed`` factors, the SS of the effects
    that involve them (afex sums the *distinct* error SS values, which differs only if
    two strata have exactly equal error SS). eps_gg = tr(SSPE)^2 / (q tr(SSPE^2));
    eps_hf = ((n+1) q gg - 2) / (q (n - q gg)) with n = N - rank X (Lecoutre, 1991),
    reported uncapped and capped at 1 only for p_hf. For 1-df within effects both
    epsilons are 1. Mauchly's test and the multivariate tests use SSPE, SSPH and n as
    R's ``mauchly.test`` and ``car::Anova`` do. This reproduces ``car::Anova(type = 3)``
    and ``afex::aov_ez``.

    References
    ----------
    .. [1] O'Brien, R. G., & Kaiser, M. K. (1985). MANOVA method for analyzing
       repeated measures designs. Psychological Bulletin, 97(2), 316-333.
    .. [2] Maxwell, S. E., & Delaney, H. D. (2004). Designing Experiments and
       Analyzing Data (2nd ed.), chapters 11-14.
    .. [3] Olejnik, S., & Algina, J. (2003). Generalized eta and omega squared
       statistics. Psychological Methods, 8(4), 434-447.
    .. [4] Lecoutre, B. (1991). A correction for the epsilon approximate test in
       repeated measures designs with two or more independent groups. Journal of
       Educational Statistics, 16(4), 371-372.

    Examples
    --------
    >>> import numpy as np, pandas as pd
    >>> from perceptlab.analysis.anova.repeated_measures import rm_anova
    >>> rng = np.random.default_rng(0)
    >>> df = pd.DataFrame([(p, a, b, rng.normal() + (a == "a2"))
    ...                    for p in range(12) for a in ["a1", "a2"] for b in ["b1", "b2", "b3"]],
    ...                   columns=["participant", "A", "B", "response"])
    >>> res = rm_anova(df, "response", "participant", within=["A", "B"])
    >>> res.anova[["effect", "df1", "df2"]].to_string(index=False)
    'effect  df1  df2\\n     A    1   11\\n     B    2   22\\n   A:B    2   22'
    """
    cells = build_cells(data, dv, subject, within, between)
    observed = as_list(observed, "observed")
    for f in observed:
        if f not in cells.between:
            raise ValueError(f"`observed` factor {f!r} is not one of the between factors")
    return _analyse(cells, observed, error)


def _analyse(cells: CellMatrix, observed: list[str], error: str = "separate") -> RMAnova:
    if error not in ERRORS:
        raise ValueError(f"`error` must be one of {ERRORS}, not {error!r}")
    strata = fit_strata(cells)
    denom = _ges_denominators(strata, observed)
    effects = [s for s in strata if s.between or s.within]
    pooled = pooled_error(strata) if error == "pooled" else None
    rows = [_anova_row(s, denom[s.name], pooled) for s in effects]
    n_cells = cells.y.shape[1]
    sph = [
        {"effect": s.name, **dict(zip(("W", "p"), mauchly(s.sspe, s.df_res, n_cells), strict=True))}
        for s in effects
        if s.within and s.sspe.shape[0] > 1
    ]
    multi = [r for s in effects if s.within for r in _multivariate_rows(s)]
    return RMAnova(
        anova=pd.DataFrame(rows, columns=ANOVA_COLUMNS),
        sphericity=pd.DataFrame(sph, columns=["effect", "W", "p"]),
        multivariate=pd.DataFrame(
            multi, columns=["effect", "test", "statistic", "F", "df1", "df2", "p"]
        ),
        cells=cell_table(cells),
        excluded=pd.DataFrame(cells.excluded, columns=["participant", "reason"]),
    )
