"""Trial-level linear mixed models with Satterthwaite (lmerTest) or Kenward-Roger (pbkrtest) df.

Use it instead of :func:`perceptlab.analysis.anova.repeated_measures.rm_anova` when participants
miss cells
(the ANOVA drops them), trial counts differ, or stimuli are a sample to generalise over
(crossed random effects of participants and stimuli).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field

import numpy as np
import pandas as pd
from perceptlab.analysis._distributions import f_sf, t_sf
from perceptlab.analysis.anova._adjust import adjust_family
from perceptlab.analysis.anova._cells import as_list, factorize, terms
from perceptlab.analysis.anova.posthoc import POSTHOC_COLUMNS, cell_grid, families
from perceptlab.analysis.mixed._kenward_roger import KenwardRoger
from perceptlab.analysis.mixed._lmm import LinearMixedModel, Satterthwaite, Term, lower_indices
from perceptlab.analysis.mixed.random_spec import parse_random
from perceptlab.analysis.options import DDF_METHODS
from threadpoolctl import threadpool_limits

TEST_COLUMNS = ["effect", "df1", "df2", "F", "p"]
FIXED_COLUMNS = ["term", "estimate", "se", "df", "t", "p"]


@dataclass(frozen=True)
class MixedResult:
    """Result of :func:`mixed_model`; the tables are tidy DataFrames.

    tests : effect, df1, df2 (Satterthwaite), F, p: type 3 F tests (lmerTest's
        ``anova(fit, type = 3)`` with sum-to-zero coding).
    fixed : term (R's names, e.g. ``smile1:head1``), estimate, se, df, t, p.
    variance : group, var1, var2, vcov (``as.data.frame(VarCorr(fit))``: variances, and
        covariances where var2 is set).
    sigma, loglik, converged, n_obs : residual SD, (restricted) log likelihood, whether the
        optimiser reported success, trials used.
    dropped : rows left out, with the reason (missing dv).
    """

    tests: pd.DataFrame
    fixed: pd.DataFrame
    variance: pd.DataFrame
    sigma: float
    loglik: float
    converged: bool
    n_obs: int
    dropped: list[dict] = field(default_factory=list)
    fit: _MixedFit | None = None  # the fit, for contrasts


def _coded(codes: np.ndarray, k: int) -> np.ndarray:
    """contr.sum columns of one factor (n x (k - 1))."""
    basis = np.vstack([np.eye(k - 1), -np.ones((1, k - 1))])
    return basis[codes]


class _Coding:
    """Fixed-effect model matrix of all factors' full factorial, named and ordered as R's."""

    def __init__(self, factors: list[str], levels: dict[str, list]):
        self.factors, self.levels = factors, levels
        self.terms = [(), *terms(factors)]

    def matrix(self, codes: dict[str, np.ndarray]) -> tuple[np.ndarray, list[str], list]:
        n = len(next(iter(codes.values()))) if codes else 0
        blocks, names, owner = [], [], []
        for term in self.terms:
            block, labels = np.ones((n, 1)), [""]
            for f in term:  # the first factor varies fastest, as in R's column order
                col = _coded(codes[f], len(self.levels[f]))
                block = (col[:, :, None] * block[:, None, :]).reshape(n, -1)
                labels = [
                    f"{prefix}:{f}{j + 1}" if prefix else f"{f}{j + 1}"
                    for j in range(col.shape[1])
                    for prefix in labels
                ]
            blocks.append(block)
            names += labels if term else ["(Intercept)"]
            owner += [term] * block.shape[1]
        return np.hstack(blocks), names, owner


@dataclass
class _MixedFit:
    coding: _Coding
    beta: np.ndarray
    satt: Satterthwaite | KenwardRoger  # the df method: contrast_1d and f_test

    def emm_rows(self, factors: list[str]) -> tuple[np.ndarray, list[tuple]]:
        """Model-matrix rows of each EMM: the grid's cells averaged with equal weights."""
        everything = self.coding.factors
        full = cell_grid(everything, self.coding.levels)
        codes = {
            f: np.array([self.coding.levels[f].index(c[i]) for c in full])
            for i, f in enumerate(everything)
        }
        x, _, _ = self.coding.matrix(codes)
        grid = cell_grid(factors, self.coding.levels)
        pos = [everything.index(f) for f in factors]
        rows = np.zeros((len(grid), x.shape[1]))
        for r, combo in enumerate(grid):
            match = [all(c[p] == v for p, v in zip(pos, combo, strict=True)) for c in full]
            rows[r] = x[np.array(match)].mean(0)
        return rows, grid


def mixed_model(
    data: pd.DataFrame,
    dv: str = "response",
    subject: str = "participant",
    within=None,
    between=None,
    random=None,
    reml: bool = True,
    ddf: str = "satterthwaite",
) -> MixedResult:
    """Fit ``dv ~ within * between + (1 | participant) [+ (1 | stimulus)] [+ slopes]``.

    Parameters
    ----------
    data : pandas.DataFrame
        Trial-level long-format data (not averaged). Rows with a missing dv are dropped
        and reported in ``dropped``.
    dv, subject, within, between
        As in :func:`perceptlab.analysis.anova.repeated_measures.rm_anova`; within and between
        factors enter
        the fixed part alike, all interactions, sum-to-zero coded.
    random : str or list of str, optional
        Random terms (default: ``[subject]``): a column name for a random intercept, e.g.
        ``["participant", "stimulus"]`` for crossed intercepts, or ``"A | participant"``
        for a random slope of within factor A (see
        :func:`~perceptlab.analysis.mixed.random_spec.parse_random`).
    reml : bool
        Restricted maximum likelihood (default, as lmer) or maximum likelihood.
    ddf : {"satterthwaite", "kenward-roger"}
        Denominator df of the tests and contrasts: Satterthwaite's (lmerTest's default), or
        Kenward-Roger's with their adjusted covariance Phi_A and scaled F (pbkrtest's
        ``KRmodcomp``; REML only; see :mod:`perceptlab.analysis.mixed._kenward_roger`).

    Returns
    -------
    MixedResult

    Notes
    -----
    The model and its fit are lme4's: V = s2 (I + Z Lambda Lambda' Z'), theta (the
    relative Cholesky factors) minimising the profiled REML deviance
    log|U'U + I| + log|X'V~X| + (n - p)(1 + log(2 pi r'V~r / (n - p))), V~ = V / s2.
    Fixed-effect SEs are sqrt(diag((X'V^-1X)^-1)). Each effect is tested by the type 3
    F = (Lb)'(L C L')^-1(Lb) / q on its coefficients, with lmerTest's Satterthwaite
    denominator df: for a contrast l, nu = 2 (l'Cl)^2 / (g'Ag), g the gradient of l'Cl in
    (theta, sigma) and A = 2 H^-1 the asymptotic covariance of (theta, sigma) from the
    Hessian H of the deviance; a q-row L is split in the eigen-directions of L C L' and their
    nu combined (Fai & Cornelius, 1996). Derivatives are central differences with
    Richardson extrapolation, as numDeriv's. With ``ddf="kenward-roger"`` the SEs, tests and
    contrasts use Phi_A and Kenward-Roger's df instead.

    References
    ----------
    .. [1] Kuznetsova, A., Brockhoff, P. B., & Christensen, R. H. B. (2017). lmerTest
       package: Tests in linear mixed effects models. J. Stat. Softw., 82(13).
    .. [2] Bates, D., Maechler, M., Bolker, B., & Walker, S. (2015). Fitting linear
       mixed-effects models using lme4. J. Stat. Softw., 67(1).
    .. [3] Baayen, R. H., Davidson, D. J., & Bates, D. M. (2008). Mixed-effects modeling
       with crossed random effects for subjects and items. J. Mem. Lang., 59(4), 390-412.

    Examples
    --------
    >>> import numpy as np, pandas as pd
    >>> from perceptlab.analysis.mixed.model import mixed_model
    >>> rng = np.random.default_rng(3)
    >>> df = pd.DataFrame([(p, a, t, rng.normal() + p % 3 + (a == "a2"))
    ...                    for p in range(12) for a in ["a1", "a2"] for t in range(4)],
    ...                   columns=["participant", "A", "trial", "response"])
    >>> res = mixed_model(df, within="A")
    >>> res.tests[["effect", "df1", "df2"]].round(6).values.tolist()
    [['A', 1, 83.0]]
    """
    if ddf not in DDF_METHODS:
        raise ValueError(f"`ddf` must be one of {DDF_METHODS}, not {ddf!r}")
    within, between = as_list(within, "within"), as_list(between, "between")
    factors = within + between
    if not factors:
        raise ValueError("give at least one `within` or `between` factor")
    rand = parse_random(random if random is not None else [subject])
    _check(data, dv, subject, factors, [g for g, _ in rand])
    for group, slopes in rand:
        for s in slopes:
            if s not in factors:
                raise ValueError(f"random slope {s!r} (for {group!r}) is not a fixed factor")
    missing = data[dv].isna().to_numpy()
    dropped = [{"rows": int(missing.sum()), "reason": f"missing {dv}"}] if missing.any() else []
    frame = data.loc[~missing]
    coded = {f: factorize(frame[f]) for f in factors}
    levels = {f: coded[f][1] for f in factors}
    for f, lev in levels.items():
        if len(lev) < 2:
            raise ValueError(f"factor {f!r} needs at least two levels, has {lev}")
    coding = _Coding(factors, levels)
    x, names, owner = coding.matrix({f: coded[f][0] for f in factors})
    z, rterms = _random_matrix(frame, rand, coded, levels)
    y = frame[dv].to_numpy(dtype=float)
    if np.linalg.matrix_rank(x) < x.shape[1]:
        raise ValueError("some factor combinations have no trials: the fixed effects are aliased")
    lmm = LinearMixedModel(y, x, z, rterms, reml)
    # thousands of small dense factorisations: BLAS threads cost far more than they give
    with threadpool_limits(1), warnings.catch_warnings():
        # the optimiser's finite differences may step where the deviance is infinite
        warnings.simplefilter("ignore", RuntimeWarning)
        theta, converged = lmm.fit()
        sigma = lmm.sigma(theta)
        varpar = np.append(theta, sigma)
        sol = lmm.solve(theta)
        satt = (
            Satterthwaite.at(lmm, varpar)
            if ddf == "satterthwaite"
            else KenwardRoger.at(lmm, theta, sigma)
        )
    fit = _MixedFit(coding, sol.beta, satt)
    return MixedResult(
        tests=_tests(fit, owner),
        fixed=_fixed(fit, names),
        variance=_variance(rterms, theta, sigma),
        sigma=sigma,
        loglik=-0.5 * lmm.profiled_deviance(theta),
        converged=converged,
        n_obs=len(y),
        dropped=dropped,
        fit=fit,
    )


def _check(data, dv, subject, factors, groups):
    if not isinstance(data, pd.DataFrame):
        raise ValueError("`data` must be a pandas DataFrame in long format")
    for arg, col in [("dv", dv), ("subject", subject)]:
        if col not in data.columns:
            raise ValueError(f"`{arg}` column {col!r} is not in data")
    for col in groups:
        if col not in data.columns:
            raise ValueError(f"random-effect column {col!r} is not in data")
    for col in factors:
        if col not in data.columns:
            raise ValueError(f"factor {col!r} is not a column of data")
    if not pd.api.types.is_numeric_dtype(data[dv]):
        raise ValueError(f"`dv` column {dv!r} must be numeric")


def _random_matrix(frame, rand, coded, levels) -> tuple[np.ndarray, list[Term]]:
    blocks, rterms = [], []
    n = len(frame)
    for group, slopes in rand:
        gcodes, glevels = factorize(frame[group])
        cols = [np.ones((n, 1))] + [_coded(coded[s][0], len(levels[s])) for s in slopes]
        xs = np.hstack(cols)
        names = ["(Intercept)"] + [f"{s}{j + 1}" for s in slopes for j in range(len(levels[s]) - 1)]
        k = xs.shape[1]
        z = np.zeros((n, len(glevels) * k))
        for j in range(k):  # level-major: each level's k effects together, as Lambda's blocks
            z[np.arange(n), gcodes * k + j] = xs[:, j]
        blocks.append(z)
        rterms.append(Term(group, tuple(names), len(glevels)))
    return np.hstack(blocks), rterms


def _tests(fit: _MixedFit, owner: list) -> pd.DataFrame:
    rows = []
    for term in fit.coding.terms[1:]:
        idx = [i for i, o in enumerate(owner) if o == term]
        lmat = np.eye(len(fit.beta))[idx]
        f, q, ddf = fit.satt.f_test(lmat, fit.beta)
        rows.append([":".join(term), q, ddf, f, float(f_sf(f, q, ddf))])
    return pd.DataFrame(rows, columns=TEST_COLUMNS)


def _fixed(fit: _MixedFit, names: list[str]) -> pd.DataFrame:
    rows = []
    for i, name in enumerate(names):
        var, df = fit.satt.contrast_1d(np.eye(len(fit.beta))[i])
        se = np.sqrt(var)
        t = fit.beta[i] / se
        rows.append([name, fit.beta[i], se, df, t, float(2 * t_sf(abs(t), df))])
    return pd.DataFrame(rows, columns=FIXED_COLUMNS)


def _variance(rterms: list[Term], theta: np.ndarray, sigma: float) -> pd.DataFrame:
    rows, at = [], 0
    for term in rterms:
        t = np.zeros((term.k, term.k))
        t[lower_indices(term.k)] = theta[at : at + term.n_theta]
        at += term.n_theta
        cov = sigma**2 * t @ t.T
        for i in range(term.k):
            rows.append([term.group, term.names[i], "", cov[i, i]])
        for j in range(term.k):
            for i in range(j + 1, term.k):
                rows.append([term.group, term.names[j], term.names[i], cov[i, j]])
    rows.append(["Residual", "", "", sigma**2])
    return pd.DataFrame(rows, columns=["group", "var1", "var2", "vcov"])


def mixed_pairwise(
    result: MixedResult, effect, adjust: str = "bonferroni", simple=False, alpha: float = 0.05
) -> pd.DataFrame:
    """Pairwise comparisons of the model's EMMs (emmeans on lmer, Satterthwaite df).

    Columns as :func:`perceptlab.analysis.anova.posthoc.pairwise`; ``model`` is ``"mixed"``.
    """
    fit = result.fit
    assert fit is not None  # mixed_model's results have it
    factors = effect.split(":") if isinstance(effect, str) else as_list(effect, "effect")
    for f in factors:
        if f not in fit.coding.factors:
            raise ValueError(f"`effect` factor {f!r} is not one of {fit.coding.factors}")
    rows_x, grid = fit.emm_rows(factors)
    out = []
    for label, by, fam in families(grid, factors, simple):
        i, j = np.array(fam).T
        lmat = rows_x[i] - rows_x[j]
        diff = lmat @ fit.beta
        var_df = [fit.satt.contrast_1d(row) for row in lmat]
        se = np.sqrt([v for v, _ in var_df])
        df = np.array([d for _, d in var_df])
        t = diff / se
        p, p_adj, crit = adjust_family(t, df, len(set(i) | set(j)), adjust, alpha)
        pos = None if by is None else factors.index(label)
        for r in range(len(fam)):
            a, b = grid[i[r]], grid[j[r]]
            name = (
                f"{' '.join(map(str, a))} - {' '.join(map(str, b))}"
                if pos is None
                else f"{a[pos]} - {b[pos]}"
            )
            lo, hi = diff[r] - crit[r] * se[r], diff[r] + crit[r] * se[r]
            out.append(
                [label, by, name, diff[r], se[r], df[r], t[r], p[r], p_adj[r], adjust, "mixed"]
                + [lo, hi]
            )
    return pd.DataFrame(out, columns=POSTHOC_COLUMNS)
