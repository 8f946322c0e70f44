"""Cell and marginal means with SD, SE and Cousineau-Morey within-participant SE."""

from __future__ import annotations

from itertools import product

import numpy as np
import pandas as pd
from perceptlab.analysis._distributions import t_ppf
from perceptlab.analysis.anova._cells import CellMatrix, build_cells, effect_name, terms
from perceptlab.analysis.anova.posthoc import emm_weights, group_stats, parse_effect

DESCRIPTIVE_COLUMNS = ["effect", "n", "mean", "sd", "se", "se_cm", "ci", "ci_cm", "emm"]


def _within_average(cells: CellMatrix, factors: list[str]) -> tuple[np.ndarray, list[tuple]]:
    """Cells x level combinations matrix averaging the cells of each combination."""
    wf = [f for f in cells.within if f in factors]
    shape = cells.within_shape
    grid = np.indices(shape).reshape(len(shape), -1) if shape else np.zeros((0, 1), int)
    combos = list(product(*[range(len(cells.within_levels[f])) for f in wf]))
    avg = np.ones((grid.shape[1], len(combos)))
    for j, combo in enumerate(combos):
        for f, level in zip(wf, combo, strict=True):
            avg[:, j] *= grid[cells.within.index(f)] == level
    avg /= avg.sum(0, keepdims=True)
    labels = [
        tuple(cells.within_levels[f][i] for f, i in zip(wf, combo, strict=True)) for combo in combos
    ]
    return avg, labels


def _effect_table(cells: CellMatrix, factors: list[str]) -> pd.DataFrame:
    wf = [f for f in cells.within if f in factors]
    bf = [f for f in cells.between if f in factors]
    avg, wlabels = _within_average(cells, factors)
    z = cells.y @ avg  # participants x within combinations: each one's marginal means
    codes = cells.between_codes[:, [cells.between.index(f) for f in bf]]
    keys, groups = (
        np.unique(codes, axis=0, return_inverse=True)
        if bf
        else (np.zeros((1, 0), int), np.zeros(cells.n_subjects, int))
    )
    groups = groups.ravel()
    j = z.shape[1]
    # Cousineau (2005) normalisation, relative to the participant's between group
    subj_mean = z.mean(1, keepdims=True)
    group_mean = pd.Series(subj_mean[:, 0]).groupby(groups).transform("mean").to_numpy()
    norm = z - subj_mean + group_mean[:, None]
    morey = np.sqrt(j / (j - 1)) if j > 1 else np.nan  # Morey (2008) bias correction
    a, b, grid = emm_weights(factors, cells)
    means = group_stats(cells)[0]
    emm = dict(zip(grid, np.einsum("kg,gc,kc->k", a, means, b), strict=True))
    rows = []
    for g in np.unique(groups):
        members = groups == g
        blabel = {f: cells.between_levels[f][k] for f, k in zip(bf, keys[g], strict=True)}
        n = int(members.sum())
        crit = t_ppf(0.975, n - 1) if n > 1 else np.nan
        for c, wlabel in enumerate(wlabels):
            sd = z[members, c].std(ddof=1) if n > 1 else np.nan
            sd_cm = norm[members, c].std(ddof=1) * morey if n > 1 else np.nan
            labels = {**blabel, **dict(zip(wf, wlabel, strict=True))}
            rows.append(
                {
                    **labels,
                    "n": n,
                    "mean": z[members, c].mean(),
                    "sd": sd,
                    "se": sd / np.sqrt(n),
                    "se_cm": sd_cm / np.sqrt(n),
                    # 95 % CI half-widths, t(n - 1) (Cousineau-Morey for ci_cm)
                    "ci": crit * sd / np.sqrt(n),
                    "ci_cm": crit * sd_cm / np.sqrt(n),
                    "emm": emm[tuple(labels[f] for f in factors)],
                }
            )
    out = pd.DataFrame(rows)
    out.insert(0, "effect", effect_name(factors))
    order = [*bf, *wf]
    return out[["effect", *order, *DESCRIPTIVE_COLUMNS[1:]]]


def descriptives(
    data: pd.DataFrame,
    dv: str = "response",
    subject: str = "participant",
    within=None,
    between=None,
    effects=None,
) -> pd.DataFrame:
    """Means, SD, SE and Cousineau-Morey SE of cells and marginals, per participant.

    Parameters
    ----------
    data, dv, subject, within, between
        As in :func:`perceptlab.analysis.anova.repeated_measures.rm_anova` (trials averaged per
        participant x cell,
        participants missing a cell dropped).
    effects : list of str, "all" or None
        Effects to describe, e.g. ``["A", "A:B"]``; ``"all"`` for every main effect and
        interaction; None (default) for the full cells of all factors.

    Returns
    -------
    pandas.DataFrame
        effect, one column per factor of the effect (NaN for factors not in it), n
        (participants), mean, sd (across participants), se = sd / sqrt(n), se_cm, emm
        (the estimated marginal mean: cells weighted equally, as in the post-hoc tests),
        ci and ci_cm: half-widths of 95 % intervals, t_{.975, n-1} times se and se_cm.

    Notes
    -----
    Each participant's marginal mean averages their cell means over the other within
    factors; mean, sd and se are over the participants of the between level(s), so a
    between marginal here weights participants equally (the post-hoc EMMs weight cells
    equally instead). ``se_cm`` is the within-participant SE of Cousineau (2005) with
    Morey's (2008) correction: each participant's marginal means are centred on their
    own mean and shifted to their group's mean, and the SD is multiplied by
    sqrt(J / (J - 1)), J the number of within level combinations of the effect. It is
    NaN for effects without within factors.

    References
    ----------
    .. [1] Cousineau, D. (2005). Confidence intervals in within-subject designs: A simpler
       solution to Loftus and Masson's method. Tutorials in Quantitative Methods for
       Psychology, 1(1), 42-45.
    .. [2] Morey, R. D. (2008). Confidence intervals from normalized data: A correction to
       Cousineau (2005). Tutorials in Quantitative Methods for Psychology, 4(2), 61-64.

    Examples
    --------
    >>> import pandas as pd
    >>> from perceptlab.analysis.anova.descriptives import descriptives
    >>> df = pd.DataFrame({"participant": [1, 1, 2, 2], "A": ["a1", "a2"] * 2,
    ...                    "response": [1.0, 3.0, 2.0, 6.0]})
    >>> descriptives(df, within="A")[["A", "n", "mean"]].values.tolist()
    [['a1', 2, 1.5], ['a2', 2, 4.5]]
    """
    cells = build_cells(data, dv, subject, within, between)
    return describe_cells(cells, effects)


def describe_cells(cells: CellMatrix, effects=None) -> pd.DataFrame:
    """:func:`descriptives` on a validated :class:`~perceptlab.analysis.anova._cells.CellMatrix`."""
    factors = list(cells.between + cells.within)
    if effects is None:
        wanted = [factors]
    elif effects == "all":
        wanted = [list(t) for t in terms(factors)]
    else:
        wanted = [parse_effect(e, cells) for e in effects]
    tables = [_effect_table(cells, f) for f in wanted]
    out = pd.concat(tables, ignore_index=True)
    return out[["effect", *[f for f in factors if f in out.columns], *DESCRIPTIVE_COLUMNS[1:]]]
