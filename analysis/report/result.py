"""One call for the whole analysis, as a JSON-ready dict, and its plain-text rendering."""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import pandas as pd
from perceptlab.analysis.anova._cells import as_list, build_cells
from perceptlab.analysis.anova._errors import comparison_error, pooled_refusal
from perceptlab.analysis.anova.descriptives import describe_cells
from perceptlab.analysis.anova.planned import contrasts_cells
from perceptlab.analysis.anova.posthoc import pairwise_cells
from perceptlab.analysis.anova.repeated_measures import _analyse
from perceptlab.analysis.options import (
    ADJUSTMENTS,
    CONTRAST_ADJUSTMENTS,
    ERRORS,
    MODELS,
    Adjustment,
    ContrastAdjustment,
    DdfMethod,
    ErrorModel,
    Model,
)

ANOVA_KEYS = [
    "effect",
    "df1",
    "df2",
    "mse",
    "F",
    "p",
    "ges",
    "pes",
    "eps_gg",
    "eps_hf",
    "p_gg",
    "p_hf",
]
MIXED_KEYS = ["effect", "df1", "df2", "F", "p"]
SPHERICITY_KEYS = ["effect", "W", "p"]
MULTIVARIATE_KEYS = ["effect", "test", "statistic", "F", "df1", "df2", "p"]
POSTHOC_KEYS = [
    "effect",
    "contrast",
    "estimate",
    "se",
    "df",
    "t",
    "p",
    "p_adj",
    "adjust",
    "model",
    "by",
    "ci_low",
    "ci_high",
]


def _plain(value):
    """numpy scalars to Python; NaN and infinities to None (JSON has no NaN)."""
    if isinstance(value, (np.integer,)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        value = float(value)
        if not math.isfinite(value):
            return None
        return int(value) if value.is_integer() and abs(value) < 2**53 else value
    if isinstance(value, np.bool_):
        return bool(value)
    if isinstance(value, np.generic):
        return value.item()
    if value is pd.NA or value is pd.NaT:
        return None
    return value


def records(frame: pd.DataFrame, keys: list[str] | None = None) -> list[dict]:
    """DataFrame rows as JSON-ready dicts (only ``keys``, in that order, if given)."""
    frame = frame if keys is None else frame[keys]
    return [{k: _plain(v) for k, v in row.items()} for row in frame.to_dict("records")]


def _exclusions(design_excluded: list[dict], report) -> list[dict]:
    out = [
        {"participant": _plain(e["participant"]), "reason": e["reason"]} for e in design_excluded
    ]
    if report is None:
        return out
    extra = report.to_dict("records") if isinstance(report, pd.DataFrame) else list(report)
    return [{k: _plain(v) for k, v in e.items()} for e in extra] + out


def posthoc_model(model: str | None, error: str) -> str:
    """The error model of the post hocs: ``model``, or "pooled" under the pooled error.

    >>> posthoc_model(None, "separate"), posthoc_model(None, "pooled")
    ('multivariate', 'pooled')
    """
    if model not in (None, *MODELS):
        raise ValueError(f"`model` must be one of {MODELS}, not {model!r}")
    if model != "mixed":
        return comparison_error(model, error)
    if error not in ERRORS:
        raise ValueError(f"`error` must be one of {ERRORS}, not {error!r}")
    if error == "pooled":
        raise pooled_refusal(model)
    return model


def dropped_rows(data: pd.DataFrame, dv: str) -> list[dict]:
    """Rows the analysis leaves out before averaging, counted per reason."""
    if dv not in getattr(data, "columns", []):
        return []
    missing = int(data[dv].isna().sum())
    return [{"rows": missing, "reason": f"missing {dv} (rows ignored)"}] if missing else []


def _warnings(cells) -> list[str]:
    out = []
    if np.ptp(cells.y) == 0:
        out.append(f"{cells.dv} has the same value in every cell: no test is defined")
    q = cells.y.shape[1] - 1
    df_res = cells.n_subjects - cells.n_groups
    if q > 0 and df_res < q:
        out.append(
            f"{cells.n_subjects} participants in {cells.n_groups} group(s) give {df_res} "
            f"residual df, fewer than the {q} within contrasts: Mauchly's test and some "
            "multivariate tests and epsilons are undefined"
        )
    return out


def analyze(
    data: pd.DataFrame,
    dv: str = "response",
    subject: str = "participant",
    within=None,
    between=None,
    posthoc=None,
    adjust: Adjustment = "bonferroni",
    simple=False,
    observed=None,
    exclusions_report=None,
    progress: Callable[[str], None] | None = None,
    model: Model | None = None,
    error: ErrorModel = "separate",
    random=None,
    contrasts=None,
    contrast_adjust: ContrastAdjustment = "none",
    ddf: DdfMethod = "satterthwaite",
) -> dict:
    """Run the ANOVA (or mixed model), post-hoc tests and descriptives; return the JSON contract.

    Parameters
    ----------
    data, dv, subject, within, between, observed
        As in :func:`perceptlab.analysis.anova.repeated_measures.rm_anova`.
    posthoc : str or list of str, optional
        Effects to compare pairwise (``"A"``, ``"A:B"``), see :func:`~.posthoc.pairwise`.
    adjust : {"tukey", "bonferroni", "holm", "sidak", "none"}
        The correction of every post hoc family; it never changes the error model.
    simple : bool or str
        Simple-effect comparisons for interaction effects (as in ``pairwise``).
    exclusions_report : list of dict or DataFrame, optional
        Participants excluded before the analysis (e.g. by the experiment's exclusion
        rules), listed first under ``"excluded"``.
    progress : callable, optional
        Called with a short message before each step (for long analyses).
    model : {"multivariate", "univariate", "mixed"}, optional
        The post hocs' error model (default multivariate, afex's; see
        :func:`~.posthoc.pairwise`), or ``"mixed"``: the trial-level linear mixed model
        of :func:`~.mixed.mixed_model` for the tests and the post hocs.
    error : {"separate", "pooled"}
        The ANOVA's error terms (see :func:`~.anova.rm_anova`); "pooled" also gives the
        post hocs the pooled error.
    random : list of str, optional
        The mixed model's random terms (default: the subject's intercept).
    contrasts : str or list of str, optional
        Planned contrasts, e.g. ``"duration=poly"`` or ``"profile=model vs SL:1,0,-1,0,0"``
        (see :func:`~.planned.planned_contrasts`), under the post hocs' error model.
    contrast_adjust : {"none", "bonferroni", "holm", "sidak"}
        The correction within each family of planned contrasts (default none, emmeans').
    ddf : {"satterthwaite", "kenward-roger"}
        The mixed model's denominator df (see :func:`~.mixed.mixed_model`).

    Returns
    -------
    dict
        ``{"anova": [...], "sphericity": [...], "multivariate": [...], "posthoc": [...],
        "contrasts": [...], "descriptives": [...], "excluded": [...], "dropped_rows": [...],
        "meta": {...}}``. Row keys: anova ``ANOVA_KEYS``; sphericity ``SPHERICITY_KEYS``;
        multivariate ``MULTIVARIATE_KEYS``; posthoc and contrasts ``POSTHOC_KEYS``
        (contrasts: the trend or custom name in ``contrast``); descriptives: effect, the
        factors, n, mean, sd, se, se_cm, ci_cm, emm; excluded: participant, reason;
        dropped_rows: rows, reason. ``meta`` names the model, error, adjustment and any
        warnings. Effect names join factor names with ":"; undefined numbers are None.

    Notes
    -----
    Rows with a missing dv are left out (counted in ``dropped_rows``); trials are then
    averaged per participant x cell, and a participant without every within cell is
    dropped (listed in ``excluded``), as afex does. The mixed model keeps every trial (and
    every participant); its descriptives use the participants with every cell.

    Examples
    --------
    >>> import numpy as np, pandas as pd
    >>> from perceptlab.analysis.report.result import analyze
    >>> rng = np.random.default_rng(2)
    >>> df = pd.DataFrame([(p, a, rng.normal()) for p in range(8) for a in ["a1", "a2", "a3"]],
    ...                   columns=["participant", "A", "response"])
    >>> res = analyze(df, within="A", posthoc="A")
    >>> sorted(res)  # doctest: +NORMALIZE_WHITESPACE
    ['anova', 'contrasts', 'descriptives', 'dropped_rows', 'excluded', 'meta',
     'multivariate', 'posthoc', 'sphericity']
    >>> res["meta"]["model"], res["posthoc"][0]["model"]
    ('multivariate', 'multivariate')
    """
    if adjust not in ADJUSTMENTS:
        raise ValueError(f"`adjust` must be one of {ADJUSTMENTS}, not {adjust!r}")
    if contrast_adjust not in CONTRAST_ADJUSTMENTS:
        raise ValueError(
            f"`contrast_adjust` must be one of {CONTRAST_ADJUSTMENTS}, not {contrast_adjust!r}"
        )
    if ddf != "satterthwaite" and model != "mixed":
        raise ValueError("`ddf` (Satterthwaite or Kenward-Roger) is a choice of the mixed model")
    ph_model = posthoc_model(model, error)
    say = progress or (lambda _msg: None)
    say("averaging trials per participant and cell")
    # the mixed model keeps participants without every cell: the cells serve the descriptives
    cells = build_cells(data, dv, subject, within, between, warn=model != "mixed")
    effects = as_list(posthoc, "posthoc")
    planned = as_list(contrasts, "contrasts")
    mixed = None
    if model == "mixed":
        from perceptlab.analysis.anova.planned import mixed_contrasts
        from perceptlab.analysis.mixed.model import mixed_model, mixed_pairwise

        say(f"linear mixed model on {int(data[dv].notna().sum())} trials")
        mixed = mixed_model(data, dv, subject, within, between, random=random, ddf=ddf)
        anova = mixed.tests.reindex(columns=ANOVA_KEYS)
        res = None
        post = [mixed_pairwise(mixed, e, adjust, simple if ":" in e else False) for e in effects]
        con = [mixed_contrasts(mixed, c, contrast_adjust) for c in planned]
    else:
        say(f"ANOVA on {cells.n_subjects} participants x {cells.y.shape[1]} cells")
        res = _analyse(cells, as_list(observed, "observed"), error)
        anova = res.anova.rename(columns={"MSE": "mse"})
        post = []
        for effect in effects:
            say(f"post hoc: {effect} ({adjust}, {ph_model} error)")
            part = simple if ":" in effect else False
            post.append(pairwise_cells(cells, effect, adjust, part, 0.05, model, error))
        con = []
        for spec in planned:
            say(f"planned contrast: {spec} ({contrast_adjust}, {ph_model} error)")
            con.append(contrasts_cells(cells, spec, contrast_adjust, 0.05, model, error))
    say("descriptives")
    desc = describe_cells(cells, "all")
    return {
        "anova": records(anova, ANOVA_KEYS),
        "sphericity": records(res.sphericity, SPHERICITY_KEYS) if res else [],
        "multivariate": records(res.multivariate, MULTIVARIATE_KEYS) if res else [],
        "posthoc": records(pd.concat(post, ignore_index=True), POSTHOC_KEYS) if post else [],
        "contrasts": records(pd.concat(con, ignore_index=True), POSTHOC_KEYS) if con else [],
        "descriptives": records(desc),
        "excluded": _exclusions([] if mixed else cells.excluded, exclusions_report),
        "dropped_rows": dropped_rows(data, dv),
        "meta": {
            "dv": dv,
            "subject": subject,
            "within": list(cells.within),
            "between": list(cells.between),
            "levels": {f: [_plain(v) for v in lv] for f, lv in cells.levels.items()},
            "n_participants": mixed_participants(data, dv, subject) if mixed else cells.n_subjects,
            "n_trials": mixed.n_obs if mixed else None,
            "model": model or ("univariate" if error == "pooled" else "multivariate"),
            "error": error,
            "posthoc_model": ph_model if effects or planned else None,
            "random": list(random or [subject]) if model == "mixed" else None,
            "ddf": ddf if model == "mixed" else None,
            "variance": records(mixed.variance) if mixed else None,
            "adjust": adjust,
            "contrast_adjust": contrast_adjust if planned else None,
            "warnings": _warnings(cells) + (_mixed_warnings(cells, mixed) if mixed else []),
            "trials_per_cell": records(res.cells) if res else [],
        },
    }


def mixed_participants(data: pd.DataFrame, dv: str, subject: str) -> int:
    """Participants with at least one trial in the mixed model."""
    return int(data.loc[data[dv].notna(), subject].nunique())


def _mixed_warnings(cells, mixed) -> list[str]:
    out = [] if mixed.converged else ["the mixed model's optimiser did not report convergence"]
    if cells.excluded:
        out.append(
            f"the descriptives use the {cells.n_subjects} participants with every cell; the "
            f"mixed model uses all trials, including {len(cells.excluded)} participant(s) "
            "missing a cell"
        )
    return out
