"""Simulated observers: answer an adaptive procedure from a known psychometric function."""

from __future__ import annotations

import numpy as np

from .psychometric import psychometric
from .quest import QuestPlus
from .staircase import Staircase


def simulate_observer(
    procedure: Staircase | QuestPlus,
    threshold: float,
    slope: float,
    function: str = "logistic",
    guess: float = 0.0,
    lapse: float = 0.0,
    rng: np.random.Generator | int | None = None,
    max_trials: int = 10_000,
) -> list[tuple[float, bool]]:
    """Run ``procedure`` to its stop with an observer answering yes with P(yes | x).

    Each answer is yes with probability :func:`~perceptlab.analysis.psychometric.psychometric`
    ``(x, threshold, slope, function, guess, lapse)``, drawn as ``rng.random() < P``.
    The procedure is updated in place; the history of this run is returned.

    Parameters
    ----------
    procedure : Staircase or QuestPlus
        A procedure with a stopping rule (or ``max_trials`` ends the run).
    threshold, slope, function, guess, lapse
        The observer's psychometric function.
    rng : numpy Generator or int seed, optional
        Source of the answers (a seed gives the same answers on every run).
    max_trials : int
        At most this many trials.

    Returns
    -------
    list of (x, yes)

    Examples
    --------
    >>> from perceptlab.analysis.observers import simulate_observer
    >>> from perceptlab.analysis.staircase import Staircase
    >>> stair = Staircase(grid=range(0, 21), start=15, stop_trials=30)
    >>> history = simulate_observer(stair, threshold=10, slope=1, rng=1)
    >>> len(history), history[0]
    (30, (15.0, True))
    >>> Staircase.from_history(history, grid=range(0, 21), start=15, stop_trials=30).stopped
    True
    """
    rng = np.random.default_rng(rng)
    history: list[tuple[float, bool]] = []
    while procedure.value is not None and len(history) < max_trials:
        x = procedure.value
        yes = bool(rng.random() < psychometric(x, threshold, slope, function, guess, lapse))
        if isinstance(procedure, QuestPlus):
            procedure.update(x, yes)
        else:
            procedure.update(yes)
        history.append((x, yes))
    return history
