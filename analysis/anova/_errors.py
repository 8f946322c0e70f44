"""Error models of the post hoc tests and planned contrasts: the covariance of the cell means.

Every comparison is a linear function ``sum(L * M)`` of the between-group x within-cell mean
matrix M (groups x cells). Its variance is ``sum_g L_g' Sigma L_g / n_g`` for a per-participant
covariance Sigma of the within cells, which is where the models differ:

* ``multivariate`` (afex's default for emmeans): Sigma = E / (N - G), the pooled within-group
  covariance of the cells, df = N - G. Each contrast has its own error; nothing about the
  covariance is assumed.
* ``univariate`` (emmeans' ``model = "univariate"``, the ``aov`` strata): Sigma =
  sum_W MSE_W P_W over the error strata W (the between-participant stratum and one per within
  effect), P_W = M_W M_W' the projection on the stratum's orthonormal contrasts M_W and
  MSE_W = tr(M_W' E M_W) / ((N - G) q_W). Sphericity is assumed within each stratum; a contrast
  that spans strata (e.g. groups compared at one within level) combines them, with
  Satterthwaite's df  (sum_W v_W)^2 / sum_W (v_W^2 / df_W).
* ``pooled`` (``aov(y ~ ... + Error(participant))``): two strata, the between-participant one
  and a single within stratum whose MSE pools the error SS of every within effect. The
  univariate model under the pooled error: callers ask for it as ``model="univariate",
  error="pooled"`` (:func:`comparison_error`), and the results name it "pooled".
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from itertools import combinations

import numpy as np
from perceptlab.analysis.anova._cells import CellMatrix
from perceptlab.analysis.anova._contrasts import within_matrix
from perceptlab.analysis.options import ERRORS, POSTHOC_MODELS

# The covariance models of the comparisons, as the results name them (column ``model``).
ERROR_MODELS: tuple[str, ...] = (*POSTHOC_MODELS, "pooled")


def comparison_error(model: str | None, error: str, stacklevel: int = 3) -> str:
    """The covariance model (one of ``ERROR_MODELS``) of comparisons under ``model`` and
    ``error``: ``model`` (default multivariate), or "pooled" for the univariate model
    under the pooled error.

    ``model="pooled"``, the old spelling of ``model="univariate", error="pooled"``, still
    works with a DeprecationWarning (``stacklevel`` points it at the caller's caller).

    >>> comparison_error(None, "separate"), comparison_error(None, "pooled")
    ('multivariate', 'pooled')
    >>> comparison_error("univariate", "pooled")
    'pooled'
    """
    if model == "pooled":
        warnings.warn(
            "model='pooled' is deprecated: write model='univariate', error='pooled' (or "
            "error='pooled' alone)",
            DeprecationWarning,
            stacklevel=stacklevel,
        )
        model, error = "univariate", "pooled"
    if model not in (None, *POSTHOC_MODELS):
        raise ValueError(f"`model` must be one of {POSTHOC_MODELS}, not {model!r}")
    if error not in ERRORS:
        raise ValueError(f"`error` must be one of {ERRORS}, not {error!r}")
    if error == "pooled":
        if model not in (None, "univariate"):
            raise pooled_refusal(model)
        return "pooled"
    return model or "multivariate"


def pooled_refusal(model: str) -> ValueError:
    """The error refusing the pooled error with ``model`` (it is a univariate model)."""
    return ValueError(
        f"the pooled error is a univariate model: it cannot be combined with "
        f"model {model!r} (leave the model out or say 'univariate')"
    )


@dataclass(frozen=True)
class ErrorModel:
    """Per-participant covariance of the within cells, as a sum of parts with their df."""

    name: str
    parts: tuple[tuple[np.ndarray, float], ...]  # (C x C covariance part, df)

    def variance_parts(self, weights: np.ndarray, sizes: np.ndarray) -> np.ndarray:
        """Variance of ``sum(L * M)`` per part, for contrasts ``weights`` (m x G x C)."""
        out = np.empty((weights.shape[0], len(self.parts)))
        for j, (sigma, _df) in enumerate(self.parts):
            quad = np.einsum("mgc,cd,mgd->mg", weights, sigma, weights)
            out[:, j] = quad @ (1.0 / sizes)
        return out

    def variance_df(self, weights: np.ndarray, sizes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Variance and (Satterthwaite) df of each contrast."""
        v = np.maximum(self.variance_parts(weights, sizes), 0.0)
        dfs = np.array([df for _, df in self.parts], dtype=float)
        total = v.sum(1)
        with np.errstate(divide="ignore", invalid="ignore"):
            df = total**2 / (v**2 / dfs).sum(1) if len(dfs) > 1 else np.full(len(total), dfs[0])
        return total, df


def within_strata(cells: CellMatrix) -> list[tuple[tuple[str, ...], np.ndarray]]:
    """Every within term (the empty term first) with its orthonormal contrast matrix."""
    out: list[tuple[tuple[str, ...], np.ndarray]] = [
        ((), within_matrix(cells.within_shape, [False] * len(cells.within)))
    ]
    for k in range(1, len(cells.within) + 1):
        for term in combinations(cells.within, k):
            out.append((term, within_matrix(cells.within_shape, [f in term for f in cells.within])))
    return out


def error_model(cells: CellMatrix, name: str, sspe: np.ndarray, df_res: int) -> ErrorModel:
    """The error model ``name`` from the pooled within-group SSP matrix ``sspe`` (C x C)."""
    if name not in ERROR_MODELS:
        raise ValueError(f"`model` must be one of {ERROR_MODELS}, not {name!r}")
    if name == "multivariate":
        return ErrorModel(name, ((sspe / df_res, float(df_res)),))
    strata = []
    for _term, m in within_strata(cells):
        q = m.shape[1]
        mse = np.trace(m.T @ sspe @ m) / (df_res * q)
        strata.append((mse, m @ m.T, float(df_res * q)))
    if name == "univariate":
        return ErrorModel(name, tuple((mse * proj, df) for mse, proj, df in strata))
    between, within = strata[0], strata[1:]
    if not within:  # no within factor: the pooled model is the between stratum alone
        return ErrorModel(name, ((between[0] * between[1], between[2]),))
    df_within = sum(df for _, _, df in within)
    mse_within = sum(mse * df for mse, _, df in within) / df_within
    identity = np.eye(sspe.shape[0])
    return ErrorModel(
        name,
        (
            (between[0] * between[1], between[2]),
            (mse_within * (identity - between[1]), df_within),
        ),
    )
