"""Threshold and slope estimates of adaptive procedures, per participant and pooled."""

from __future__ import annotations

import zlib

import numpy as np
import pandas as pd
from perceptlab.analysis.adaptive.psychometric import _check, fit_counts_batch, fit_psychometric
from perceptlab.analysis.adaptive.staircase import track_reversals

THRESHOLD_COLUMNS = [
    "n_trials",
    "threshold",
    "threshold_ci_low",
    "threshold_ci_high",
    "slope",
    "slope_ci_low",
    "slope_ci_high",
    "reversals_mean",
    "at_bound",
    "method",
]


def threshold_estimates(
    data: pd.DataFrame,
    x: str = "x",
    yes: str = "yes",
    participant: str = "participant",
    procedure: str = "procedure",
    function: str = "logistic",
    guess: float = 0.0,
    lapse: float = 0.0,
    n_boot: int = 1000,
    ci: float = 0.95,
    seed: int = 0,
    reversals: int | None = None,
    group: str | None = None,
    trial_order: str | None = None,
) -> pd.DataFrame:
    """Threshold and slope with bootstrap CIs per participant x procedure, and pooled.

    Per participant and procedure (or ``group``): the ML fit of the psychometric function
    (:func:`~perceptlab.analysis.adaptive.psychometric.fit_psychometric`, guess and lapse fixed) to
    its trials, with a nonparametric bootstrap over trials (``n_boot`` resamples of the
    trials with replacement, refitted) and percentile CIs. Wichmann & Hill (2001b) bootstrap
    parametrically; resampling trials is the simpler choice, and for an adaptive track it is
    approximate: it treats the x values shown as fixed, though each followed from the answers
    before it (the 95 % intervals of 200 simulated staircase observers of 60 trials held the
    true threshold for about 88 % of them). Pooled
    (participant = "pooled"): the fit of every participant's trials together, with a cluster
    bootstrap over participants (participants resampled with replacement, all their trials
    with them), so the CI reflects the spread between participants.

    Resamples in which every answer is alike (or every trial has the same x) have no
    estimate; they are dropped and counted in ``method``. ``at_bound`` flags an estimate at
    a bound of the fit (separated answers: the slope is then the bound, not an estimate).

    ``reversals_mean`` (Levitt's estimate, meaningful for staircases): with ``trial_order``
    naming a column that orders each participant's trials, the reversals of each
    participant x procedure x track are recomputed
    (:func:`~perceptlab.analysis.adaptive.staircase.track_reversals`; not seen are a reversal at an
    end of the grid, where the track cannot move, and one made by the last answer, whose
    next value was never presented), and the mean of the last ``reversals``
    of them (all if None) is given, the reversals of the procedures of a group taken
    together; pooled: the mean over participants. Without ``trial_order`` it is NaN.

    Parameters
    ----------
    data : DataFrame
        One row per trial (the export's rows); rows without x, yes or procedure (rating or
        pair trials) are left out.
    x, yes, participant, procedure : str
        Column names: stimulus value, answer (1/0 or bool), participant, procedure.
    function, guess, lapse
        The psychometric function fitted (see :func:`~perceptlab.analysis.adaptive.psychometric.
        psychometric`).
    n_boot : int
        Bootstrap resamples (0: no CIs).
    ci : float
        Coverage of the percentile CIs.
    seed : int
        Seed of the bootstrap; each row's resamples depend only on the seed and the row's
        labels, so adding a participant leaves the others' CIs as they were.
    reversals : int, optional
        How many of the last reversals ``reversals_mean`` averages (all if None).
    group : str, optional
        A column whose levels each get one estimate instead of each procedure (e.g. two
        interleaved staircases of one condition, one ascending, one descending); the output
        names this column instead of ``procedure``.
    trial_order : str, optional
        Column ordering each participant's trials (for ``reversals_mean``).

    Returns
    -------
    DataFrame
        participant, procedure (or ``group``), n_trials, threshold, threshold_ci_low,
        threshold_ci_high, slope, slope_ci_low, slope_ci_high, reversals_mean, at_bound,
        method: per procedure, one row per participant then the pooled row.

    References
    ----------
    Wichmann, F. A. & Hill, N. J. (2001a, b). The psychometric function: I. Fitting,
    sampling, and goodness of fit; II. Bootstrap-based confidence intervals and sampling.
    Perception & Psychophysics 63(8), 1293-1313 and 1314-1329. Levitt, H. (1971), J. Acoust.
    Soc. Am. 49(2B), 467-477.

    Examples
    --------
    >>> import pandas as pd
    >>> from perceptlab.analysis.adaptive.thresholds import threshold_estimates
    >>> data = pd.DataFrame({"participant": ["p1"] * 8 + ["p2"] * 8 + ["p3"] * 8,
    ...     "procedure": "s", "x": [8, 9, 10, 11, 8, 9, 10, 11] * 3,
    ...     "yes": [0, 0, 1, 1, 0, 1, 0, 1] + [0, 0, 0, 1, 0, 1, 1, 1] + [0, 0, 0, 1, 0, 0, 1, 1]})
    >>> out = threshold_estimates(data, n_boot=200)
    >>> out[["participant", "n_trials", "threshold"]].round(3).values.tolist()
    [['p1', 8, 9.5], ['p2', 8, 9.5], ['p3', 8, 10.0], ['pooled', 24, 9.672]]
    >>> out.loc[3, ["threshold_ci_low", "threshold_ci_high"]].round(3).tolist()
    [9.5, 10.0]
    """
    _check(function, guess, lapse)
    if not 0 < ci < 1:
        raise ValueError(f"ci must be in (0, 1), not {ci}")
    unit = group or procedure
    needed = [x, yes, participant, unit] + [c for c in (procedure, trial_order) if c]
    needed = list(dict.fromkeys(needed if trial_order else needed[:4]))
    missing = [c for c in needed if c not in data.columns]
    if missing:
        raise ValueError(f"data has no column {missing[0]!r} (columns: {list(data.columns)})")
    trials = data.dropna(subset=[x, yes, unit]).copy()
    trials[yes] = trials[yes].astype(float)
    if not trials[yes].isin([0.0, 1.0]).all():
        raise ValueError(f"column {yes!r} must hold 1/0 (or booleans)")
    options = dict(function=function, guess=guess, lapse=lapse)
    note = f"ML {function} fit (guess {guess:g}, lapse {lapse:g})"
    lo_q, hi_q = 50 * (1 - ci), 50 * (1 + ci)
    rows = []
    for level, cell in trials.groupby(unit, sort=True):
        revs = _reversals(cell, x, participant, procedure, trial_order, reversals)
        for who, own in cell.groupby(participant, sort=True):
            values, answers = own[x].to_numpy(float), own[yes].to_numpy(float)
            ux, inv = np.unique(values, return_inverse=True)
            onehot = np.eye(ux.size)[inv]
            rng = _rng(seed, who, level)
            weights = rng.multinomial(len(own), np.full(len(own), 1 / len(own)), size=n_boot)
            boot = (ux, weights @ (onehot * answers[:, None]), weights @ onehot)
            rows.append(
                _row(who, level, values, answers, boot, revs.get(who, np.nan), options)
                | {"method": f"{note}; {ci:.0%} percentile CI, bootstrap over trials"}
            )
        rows.append(_pooled(cell, x, yes, participant, level, revs, options, n_boot, seed))
        rows[-1]["method"] = f"{note}; {ci:.0%} percentile CI, cluster bootstrap over participants"
    for row in rows:
        row["method"] += _finish(row, n_boot, lo_q, hi_q)
    out = pd.DataFrame(rows).rename(columns={"participant": participant, "unit": unit})
    return out.reindex(columns=[participant, unit, *THRESHOLD_COLUMNS])


def _finish(row: dict, n_boot: int, lo_q: float, hi_q: float) -> str:
    """Fill in the CIs from the row's bootstrap estimates; the note on them."""
    boot_t, boot_s = row.pop("_boot")
    failed = row.pop("_failed", None)
    if failed:
        return f" (no estimate: {failed})"
    if n_boot == 0:
        return " (no bootstrap asked for)"
    if len(boot_t) == 0 or np.isfinite(boot_t).sum() < 2:
        return " (no CI: a single participant, or too few resamples with an estimate)"
    row["threshold_ci_low"], row["threshold_ci_high"] = np.nanpercentile(boot_t, [lo_q, hi_q])
    row["slope_ci_low"], row["slope_ci_high"] = np.nanpercentile(boot_s, [lo_q, hi_q])
    dropped = int(np.isnan(boot_t).sum())
    return f" ({len(boot_t)} resamples" + (
        f", {dropped} without an estimate dropped)" if dropped else ")"
    )


def _rng(seed: int, *labels) -> np.random.Generator:
    """A generator depending only on the seed and the labels (stable across machines)."""
    key = zlib.crc32(repr(tuple(str(v) for v in labels)).encode())
    return np.random.default_rng([seed, key])


def _row(who, level, values, answers, boot, revs: float, options) -> dict:
    row = {"participant": who, "unit": level, "n_trials": len(values), "reversals_mean": revs}
    try:
        fit = fit_psychometric(values, answers, **options)
    except ValueError as err:
        return (
            row
            | {"threshold": np.nan, "slope": np.nan, "at_bound": False, "_boot": ([], [])}
            | {"_failed": str(err)}
        )
    row |= {"threshold": fit["threshold"], "slope": fit["slope"], "at_bound": fit["at_bound"]}
    ux, k, n = boot
    if len(k) == 0:
        row["_boot"] = ([], [])
        return row
    t, s, _ = fit_counts_batch(ux, k, n, **options, start=(fit["threshold"], fit["slope"]))
    row["_boot"] = (t, s)
    return row


def _pooled(cell, x, yes, participant, level, revs, options, n_boot, seed) -> dict:
    values, answers = cell[x].to_numpy(float), cell[yes].to_numpy(float)
    ux, inv = np.unique(values, return_inverse=True)
    codes, who = pd.factorize(cell[participant], sort=True)
    size = (len(who), ux.size)
    k = np.zeros(size)
    n = np.zeros(size)
    np.add.at(k, (codes, inv), answers)
    np.add.at(n, (codes, inv), 1.0)
    rng = _rng(seed, "pooled", level)
    weights: np.ndarray
    if len(who) >= 2:
        weights = rng.multinomial(len(who), np.full(len(who), 1 / len(who)), size=n_boot)
    else:  # one participant: a cluster bootstrap has nothing to resample
        weights = np.zeros((0, len(who)))
    finite = [v for v in revs.values() if np.isfinite(v)]
    mean_revs = float(np.mean(finite)) if finite else np.nan
    return _row(
        "pooled", level, values, answers, (ux, weights @ k, weights @ n), mean_revs, options
    )


def _reversals(cell, x, participant, procedure, trial_order, last) -> dict:
    """Per participant: the mean of the last ``last`` reversals of each procedure's track."""
    if not trial_order:
        return {}
    out = {}
    for who, own in cell.groupby(participant, sort=True):
        values = []
        for _, track in own.sort_values(trial_order, kind="stable").groupby(procedure, sort=True):
            found = track_reversals(track[x].to_numpy(float))
            values += found if last is None else found[-last:] if last > 0 else []
        out[who] = float(np.mean(values)) if values else np.nan
    return out
