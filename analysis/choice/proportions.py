"""Two-alternative forced-choice (2AFC) trials: proportion chosen per pair and order bias.

Both take the long export (one row per choice trial) and test proportions exactly: the
binomial test against 1/2 and the Clopper-Pearson interval. Bradley-Terry scale values are in
:mod:`.scale_values`.

References
----------
Clopper, C. J., & Pearson, E. S. (1934). The use of confidence or fiducial limits illustrated
in the case of the binomial. *Biometrika*, 26(4), 404-413.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
from perceptlab.analysis.anova._adjust import P_ADJUSTMENTS, adjust_p
from scipy import stats

POOLING_NOTE = (
    "Trials are pooled over participants: the binomial tests treat every choice as "
    "independent, which overstates the evidence when participants differ in preference."
)
PAIR_COLUMNS = [
    "pair",
    "alternative_a",
    "alternative_b",
    "n",
    "k",
    "proportion",
    "p",
    "p_adj",
    "ci_low",
    "ci_high",
    "participants",
]


def exact_binomial(k: int, n: int, ci: float = 0.95) -> tuple[float, float, float]:
    """Two-sided exact binomial p against 1/2 and the Clopper-Pearson interval of k / n.

    p sums the probabilities of every outcome no more likely than k under Binomial(n, 1/2)
    (R's ``binom.test``); the interval's bounds are the Beta quantiles
    ``B(alpha/2; k, n - k + 1)`` and ``B(1 - alpha/2; k + 1, n - k)`` (Clopper & Pearson 1934).

    Examples
    --------
    >>> p, low, high = exact_binomial(7, 24)
    >>> round(p, 4), round(low, 4), round(high, 4)
    (0.0639, 0.1262, 0.5109)
    """
    test = stats.binomtest(int(k), int(n), 0.5)
    interval = test.proportion_ci(confidence_level=ci, method="exact")
    return float(test.pvalue), float(interval.low), float(interval.high)


def _require(data: pd.DataFrame, columns: list[str], what: str) -> None:
    missing = [c for c in columns if c not in data.columns]
    if missing:
        raise ValueError(f"{what} needs the column(s) {missing}; the data have {list(data)}")


def pair_proportions(
    data: pd.DataFrame,
    pair: str | None = "stimulus",
    chosen: str = "chosen",
    unchosen: str = "unchosen",
    participant: str = "participant",
    adjust: str = "holm",
    ci: float = 0.95,
) -> pd.DataFrame:
    r"""Proportion of trials on which each pair's first-named alternative was chosen.

    A pair is the unordered set of its two alternatives (``{chosen, unchosen}``: both
    presentation orders count together), named ``"a vs b"`` with ``alternative_a`` before
    ``alternative_b`` in byte order. Where the column ``pair`` is present and filled, its
    value names the pair instead, and each of its values must hold exactly two alternatives.
    Per pair, with :math:`k` the times :math:`a` was chosen in :math:`n` trials:

    .. math:: \hat\pi = k / n, \qquad
              p = \sum_{j:\, P(j) \le P(k)} \binom{n}{j} 2^{-n}

    (two-sided exact test of :math:`\pi = 1/2`), the Clopper & Pearson (1934) interval and
    the family-wise adjusted p over the pairs (``adjust``: holm or bonferroni as R's
    ``p.adjust``, sidak :math:`1 - (1 - p)^m`, or none; the intervals are not adjusted).

    Trials are pooled over participants (``participants`` counts them): the test treats every
    choice as independent (``result.attrs["note"]`` says so for a report).

    Parameters
    ----------
    data : DataFrame
        One row per choice trial, as the export gives them.
    pair : str or None
        Column naming the pair; None, absent or empty: pairs are the sets of alternatives.
    chosen, unchosen : str
        Columns of the alternative chosen and the one not chosen.
    participant : str
        Column of the participant (only counted).
    adjust : str
        Multiplicity adjustment over the pairs.
    ci : float
        Confidence level of the intervals.

    Returns
    -------
    DataFrame
        pair, alternative_a, alternative_b, n, k, proportion, p, p_adj, ci_low, ci_high,
        participants; one row per pair, in order of the pair's name.

    Examples
    --------
    >>> trials = pd.DataFrame({"participant": ["p1"] * 5 + ["p2"] * 5,
    ...     "chosen":   ["A", "A", "B", "A", "A", "A", "C", "C", "A", "C"],
    ...     "unchosen": ["B", "B", "A", "B", "B", "C", "A", "A", "C", "A"]})
    >>> pair_proportions(trials)[["pair", "n", "k", "proportion", "p"]].round(4)
         pair  n  k  proportion      p
    0  A vs B  5  4         0.8  0.375
    1  A vs C  5  2         0.4  1.000
    """
    if adjust not in P_ADJUSTMENTS:
        raise ValueError(f"`adjust` must be one of {P_ADJUSTMENTS}, not {adjust!r}")
    _require(data, [chosen, unchosen], "pair_proportions")
    rows = data[data[chosen].notna() & data[unchosen].notna()]
    won = rows[chosen].astype(str)
    lost = rows[unchosen].astype(str)
    same = won == lost
    if same.any():
        raise ValueError(f"{int(same.sum())} trial(s) have the same {chosen} and {unchosen}")
    low = np.array([min(w, v) for w, v in zip(won, lost, strict=True)], dtype=object)
    high = np.array([max(w, v) for w, v in zip(won, lost, strict=True)], dtype=object)
    named = pair is not None and pair in rows.columns and rows[pair].notna().any()
    if named:
        key = rows[pair].astype(str).to_numpy()
    else:
        key = np.array([f"{a} vs {b}" for a, b in zip(low, high, strict=True)], dtype=object)
    out = []
    for name in sorted(set(key)):
        mask = key == name
        alternatives = sorted(set(low[mask]) | set(high[mask]))
        if len(alternatives) != 2:
            raise ValueError(
                f"{pair} {name!r} has {len(alternatives)} alternatives {alternatives}, not 2: "
                f"pass pair=None to pair trials by their alternatives"
            )
        a, b = alternatives
        n = int(mask.sum())
        k = int((won.to_numpy()[mask] == a).sum())
        p, ci_low, ci_high = exact_binomial(k, n, ci)
        participants = rows.loc[mask, participant].nunique() if participant in rows else None
        out.append(
            {"pair": name, "alternative_a": a, "alternative_b": b, "n": n, "k": k,
             "proportion": k / n, "p": p, "ci_low": ci_low, "ci_high": ci_high,
             "participants": participants}
        )  # fmt: skip
    result = pd.DataFrame(out, columns=[c for c in PAIR_COLUMNS if c != "p_adj"])
    result.insert(7, "p_adj", adjust_p(result["p"].to_numpy(), adjust) if out else [])
    result.attrs["note"] = POOLING_NOTE
    result.attrs["adjust"] = adjust
    return result


def order_bias(
    data: pd.DataFrame,
    response: str = "response",
    first: str = "first",
    chosen: str = "chosen",
    ci: float = 0.95,
) -> dict:
    r"""Exact test of a preference for the first-shown alternative, whatever it was.

    :math:`k` counts the trials whose choice was the alternative shown first (``response``
    == 1, the position chosen; without that column, ``first`` == ``chosen``) out of
    :math:`n`; :math:`\hat\pi = k / n` is tested against 1/2 exactly, with the Clopper &
    Pearson (1934) interval (see :func:`exact_binomial`). Trials are pooled over participants.

    Returns
    -------
    dict
        n, k, proportion, p, ci_low, ci_high.

    Examples
    --------
    >>> trials = pd.DataFrame({"response": [1, 1, 2, 1, 1, 1, 2, 1, 1, 1]})
    >>> {k: round(v, 4) for k, v in order_bias(trials).items()}
    {'n': 10, 'k': 8, 'proportion': 0.8, 'p': 0.1094, 'ci_low': 0.4439, 'ci_high': 0.9748}
    """
    if response in data.columns and data[response].notna().any():
        values = data[response].dropna()
        bad = sorted(set(values.astype(str)) - {"1", "2", "1.0", "2.0"})
        if bad:
            raise ValueError(f"{response} must be the position chosen, 1 or 2, not {bad}")
        firsts = values.astype(float) == 1
    else:
        _require(data, [first, chosen], "order_bias without a response column")
        rows = data[data[first].notna() & data[chosen].notna()]
        firsts = rows[first].astype(str) == rows[chosen].astype(str)
    n = int(len(firsts))
    if n == 0:
        raise ValueError("order_bias: no choice trials")
    k = int(firsts.sum())
    p, ci_low, ci_high = exact_binomial(k, n, ci)
    return {"n": n, "k": k, "proportion": k / n, "p": p, "ci_low": ci_low, "ci_high": ci_high}
