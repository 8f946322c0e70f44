r"""Bradley-Terry scale values of paired comparisons, by maximum likelihood.

Bradley & Terry (1952) give each item :math:`i` a worth :math:`\pi_i > 0` with

.. math:: P(i \text{ chosen over } j) = \frac{\pi_i}{\pi_i + \pi_j}
          = \operatorname{logit}^{-1}(\lambda_i - \lambda_j), \qquad \lambda_i = \log \pi_i,

a logistic regression without intercept on the difference design matrix (a row per pair
:math:`(i, j)`: +1 in column :math:`i`, -1 in column :math:`j`; Agresti 2013, the
Bradley-Terry model in the chapter on matched pairs). The reference item's :math:`\lambda` is
fixed at 0 (the first item, as R's BradleyTerry2 and
``glm(cbind(wins, losses) ~ 0 + X, family = binomial)`` with that column dropped do). The ML
estimate exists iff every split of the items into two sets has a choice of each set over the
other (Zermelo 1929; Ford 1957): the comparison graph is connected and no set of items never
lost (or never won) against the rest.

References
----------
Bradley, R. A., & Terry, M. E. (1952). Rank analysis of incomplete block designs: I. The
method of paired comparisons. *Biometrika*, 39(3/4), 324-345.
Agresti, A. (2013). *Categorical Data Analysis* (3rd ed.). Wiley.
Zermelo, E. (1929). Die Berechnung der Turnier-Ergebnisse als ein Maximumproblem der
Wahrscheinlichkeitsrechnung. *Mathematische Zeitschrift*, 29, 436-460.
Ford, L. R. (1957). Solution of a ranking problem from binary comparisons. *The American
Mathematical Monthly*, 64(8), 28-33.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
from scipy import sparse, stats
from scipy.sparse import csgraph

BT_COLUMNS = ["item", "scale", "se", "ci_low", "ci_high", "worth", "wins", "n_comparisons"]
TEST_COLUMNS = ["items", "comparisons", "chi2", "df", "p", "deviance", "deviance_df"]


def _counts(winners: np.ndarray, losers: np.ndarray):
    """Items in byte order and, per compared pair i < j, the wins of i and the trials."""
    items = sorted(set(winners) | set(losers))
    index = {item: n for n, item in enumerate(items)}
    w = np.array([index[v] for v in winners])
    v = np.array([index[v] for v in losers])
    lo, hi = np.minimum(w, v), np.maximum(w, v)
    pairs, inverse = np.unique(np.stack([lo, hi], axis=1), axis=0, return_inverse=True)
    inverse = inverse.ravel()
    n = np.bincount(inverse, minlength=len(pairs)).astype(float)
    wins_lo = np.bincount(inverse, weights=(w == lo).astype(float), minlength=len(pairs))
    return items, pairs[:, 0], pairs[:, 1], wins_lo, n


def _check_estimable(items: list[str], i, j, wins, n) -> None:
    k = len(items)
    both = sparse.coo_matrix((np.ones(len(i)), (i, j)), shape=(k, k))
    n_parts, labels = csgraph.connected_components(both, directed=False)
    if n_parts > 1:
        parts = [sorted(items[m] for m in np.flatnonzero(labels == c)) for c in range(n_parts)]
        raise ValueError(
            f"the comparison graph is not connected: the item sets {parts} were never "
            "compared with each other, so their scale values have no common origin; analyse "
            "the sets separately"
        )
    # an edge a -> b where a was chosen over b at least once
    beat = (np.concatenate([i, j]), np.concatenate([j, i]))
    counts = np.concatenate([wins, n - wins])
    keep = counts > 0
    graph = sparse.coo_matrix((counts[keep], (beat[0][keep], beat[1][keep])), shape=(k, k))
    n_parts, labels = csgraph.connected_components(graph, directed=True, connection="strong")
    if n_parts == 1:
        return
    rows = graph.tocsr()
    problems: list[str] = []
    for c in range(n_parts):
        members = np.flatnonzero(labels == c)
        others = np.flatnonzero(labels != c)
        never_lost = rows[others][:, members].sum() == 0
        never_won = rows[members][:, others].sum() == 0
        if not (never_lost or never_won):
            continue
        names = [items[m] for m in members]
        sign = "+" if never_lost else "-"
        if len(names) == 1:
            trials = int(n[(i == members[0]) | (j == members[0])].sum())
            verb = "was chosen in" if never_lost else "lost"
            problems.append(f"item {names[0]!r} {verb} all its {trials} comparisons "
                            f"(scale {sign}infinity)")  # fmt: skip
        else:
            verb = "never lost" if never_lost else "never won"
            problems.append(f"items {names} {verb} against the others (scale {sign}infinity)")
    raise ValueError("no maximum-likelihood Bradley-Terry estimate: " + "; ".join(problems))


def _fit(k: int, i, j, wins, n, reference: int):
    """ML scale values (reference 0), their covariance and the log likelihood (Newton)."""
    free = [m for m in range(k) if m != reference]
    design = np.zeros((len(i), k))
    design[np.arange(len(i)), i] = 1.0
    design[np.arange(len(i)), j] = -1.0
    design = design[:, free]

    def loglik(beta):
        eta = design @ beta
        return float(np.sum(wins * eta - n * np.logaddexp(0.0, eta)))

    beta = np.zeros(len(free))
    current = loglik(beta)
    for _ in range(200):
        prob = 1.0 / (1.0 + np.exp(-(design @ beta)))
        info = design.T @ (design * (n * prob * (1 - prob))[:, None])
        step = np.linalg.solve(info, design.T @ (wins - n * prob))
        scale = 1.0
        while loglik(beta + scale * step) < current - 1e-12 and scale > 1e-6:
            scale /= 2  # step halving: the log likelihood never goes down
        beta = beta + scale * step
        current = loglik(beta)
        if np.max(np.abs(step)) < 1e-10:
            break
    prob = 1.0 / (1.0 + np.exp(-(design @ beta)))
    info = design.T @ (design * (n * prob * (1 - prob))[:, None])
    cov = np.linalg.inv(info)
    full = np.zeros(k)
    full[free] = beta
    se = np.full(k, np.nan)
    se[free] = np.sqrt(np.diag(cov))
    return full, se, current, prob


def _groups(data: pd.DataFrame, winner: str, loser: str, by: str | None):
    for column in [winner, loser] + ([by] if by else []):
        if column not in data.columns:
            raise ValueError(
                f"bradley_terry needs the column {column!r}; the data have {list(data)}"
            )
    rows = data[data[winner].notna() & data[loser].notna()]
    same = rows[winner].astype(str) == rows[loser].astype(str)
    if same.any():
        raise ValueError(f"{int(same.sum())} row(s) have the same {winner} and {loser}")
    if rows.empty:
        raise ValueError(f"no rows with both {winner} and {loser}")
    if by is None:
        yield None, rows
        return
    yield from rows[rows[by].notna()].groupby(by, sort=True)


def _one(sub: pd.DataFrame, winner: str, loser: str, reference, where: str):
    winners = sub[winner].astype(str).to_numpy()
    losers = sub[loser].astype(str).to_numpy()
    items, i, j, wins, n = _counts(winners, losers)
    ref = items[0] if reference is None else str(reference)
    if ref not in items:
        raise ValueError(f"reference {ref!r} is not among the items {items}{where}")
    try:
        _check_estimable(items, i, j, wins, n)
    except ValueError as error:
        raise ValueError(f"{error}{where}") from None
    scale, se, ll, prob = _fit(len(items), i, j, wins, n, items.index(ref))
    return items, i, j, wins, n, scale, se, ll, prob, winners, losers


def bradley_terry(
    data: pd.DataFrame,
    winner: str = "chosen",
    loser: str = "unchosen",
    reference: str | None = None,
    by: str | None = None,
    ci: float = 0.95,
) -> pd.DataFrame:
    r"""Bradley-Terry scale values (log worths) of the items, by maximum likelihood.

    Maximises :math:`\ell(\lambda) = \sum_{i<j} w_{ij}(\lambda_i - \lambda_j) - n_{ij}
    \log(1 + e^{\lambda_i - \lambda_j})` (:math:`w_{ij}` choices of :math:`i` in the
    :math:`n_{ij}` trials of the pair) by Newton's method with :math:`\lambda_{ref} = 0`;
    ``se`` from the inverse of the Fisher information
    :math:`X^\top \operatorname{diag}(n\,p(1-p)) X`, Wald intervals
    :math:`\hat\lambda \pm z_{1-\alpha/2}\,se` (none for the reference), and the worths
    :math:`\pi_i = e^{\lambda_i} / \sum_m e^{\lambda_m}`. The same numbers as R's
    ``glm(cbind(wins, n - wins) ~ 0 + X, family = binomial)`` on the difference design
    matrix without the reference's column.

    Parameters
    ----------
    data : DataFrame
        One row per comparison; rows missing the winner or the loser are left out (the
        count is in ``result.attrs["dropped"]``).
    winner, loser : str
        Columns of the item chosen and the item not chosen: ``chosen``/``unchosen`` for
        stimuli, ``chosen_level``/``unchosen_level`` for the levels of a compared factor.
    reference : str, optional
        The item whose scale value is 0; default the first item in byte order (R's first
        factor level).
    by : str, optional
        A column: one fit per value (e.g. a factor the compared stimuli share); its value
        leads each row.
    ci : float
        Confidence level of the intervals.

    Returns
    -------
    DataFrame
        [by,] item, scale, se, ci_low, ci_high, worth, wins, n_comparisons.

    Raises
    ------
    ValueError
        When the ML estimate does not exist: a disconnected comparison graph, or an item (a
        set of items) that was always or never chosen against the rest; the message names it.

    Examples
    --------
    >>> trials = pd.DataFrame({
    ...     "chosen":   ["A", "A", "B", "A", "C", "C", "B", "A", "B", "C"],
    ...     "unchosen": ["B", "C", "A", "B", "A", "B", "C", "C", "C", "A"]})
    >>> bradley_terry(trials)[["item", "scale", "se", "worth"]].round(3)
      item  scale     se  worth
    0    A  0.000    NaN  0.396
    1    B -0.183  0.927  0.330
    2    C -0.367  0.864  0.274
    """
    z = stats.norm.ppf(0.5 + ci / 2)
    frames = []
    used = 0
    for value, sub in _groups(data, winner, loser, by):
        where = "" if by is None else f" (for {by} = {value!r})"
        items, i, j, wins, n, scale, se, _, _, winners, losers = _one(
            sub, winner, loser, reference, where
        )
        used += len(sub)
        worth = np.exp(scale - scale.max())
        frame = pd.DataFrame(
            {"item": items, "scale": scale, "se": se, "ci_low": scale - z * se,
             "ci_high": scale + z * se, "worth": worth / worth.sum(),
             "wins": [int((winners == t).sum()) for t in items],
             "n_comparisons": [int((winners == t).sum() + (losers == t).sum()) for t in items]}
        )  # fmt: skip
        if by is not None:
            frame.insert(0, by, value)
        frames.append(frame)
    result = pd.concat(frames, ignore_index=True)
    result.attrs["dropped"] = len(data) - used
    return result


def bradley_terry_test(
    data: pd.DataFrame, winner: str = "chosen", loser: str = "unchosen", by: str | None = None
) -> pd.DataFrame:
    r"""Likelihood-ratio test that all items have the same scale value, and the model's fit.

    :math:`G^2 = 2(\ell(\hat\lambda) - \ell(0))` on :math:`k - 1` df (:math:`\ell(0) =
    -\log 2 \sum n_{ij}`), R's ``null.deviance - deviance`` of the ``glm`` of
    :func:`bradley_terry`; ``deviance`` is that fit's residual deviance against the saturated
    model of the pair counts, on (pairs - k + 1) df: a test of the Bradley-Terry model itself
    when every pair has enough trials.

    Returns
    -------
    DataFrame
        [by,] items, comparisons, chi2, df, p, deviance, deviance_df.

    Examples
    --------
    >>> trials = pd.DataFrame({"chosen": ["A"] * 8 + ["B"] * 2 + ["B"] * 6 + ["C"] * 4
    ...     + ["A"] * 7 + ["C"] * 3, "unchosen": ["B"] * 8 + ["A"] * 2 + ["C"] * 6
    ...     + ["B"] * 4 + ["C"] * 7 + ["A"] * 3})
    >>> bradley_terry_test(trials).round(4)
       items  comparisons    chi2  df       p  deviance  deviance_df
    0      3           30  5.3053   2  0.0705     0.598            1
    """
    rows = []
    for value, sub in _groups(data, winner, loser, by):
        where = "" if by is None else f" (for {by} = {value!r})"
        items, _, _, wins, n, _, _, ll, prob, _, _ = _one(sub, winner, loser, None, where)
        expected = n * prob
        with np.errstate(divide="ignore", invalid="ignore"):
            terms = np.where(wins > 0, wins * np.log(wins / expected), 0.0) + np.where(
                n - wins > 0, (n - wins) * np.log((n - wins) / (n - expected)), 0.0
            )
        chi2 = 2 * (ll + np.log(2) * n.sum())
        k = len(items)
        deviance = max(0.0, float(2 * terms.sum()))  # not -1e-15 for a saturated fit
        row = {"items": k, "comparisons": int(n.sum()), "chi2": float(chi2), "df": k - 1,
               "p": float(stats.chi2.sf(chi2, k - 1)), "deviance": deviance,
               "deviance_df": len(n) - k + 1}  # fmt: skip
        rows.append(({by: value} if by is not None else {}) | row)
    return pd.DataFrame(rows)
