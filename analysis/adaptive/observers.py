"""Simulated observers: answers from a known psychometric function, for tests and bots."""

from __future__ import annotations

from typing import Any

import numpy as np
from perceptlab.analysis.adaptive.psychometric import psychometric
from perceptlab.analysis.adaptive.quest import QuestPlus
from perceptlab.analysis.adaptive.staircase import Staircase


class Observer:
    """A simulated observer: answers yes at x with probability P(yes | x).

    ``P`` is :func:`~perceptlab.analysis.adaptive.psychometric.psychometric` with the observer's
    parameters; each answer is ``rng.random() < P`` (one draw per answer, so a seed gives the
    same answers to the same values). For bots answering trial by trial, e.g. over HTTP.

    Examples
    --------
    >>> from perceptlab.analysis.adaptive.observers import Observer
    >>> bot = Observer(threshold=10, slope=2, rng=3)
    >>> [bot.answer(x) for x in (6, 10, 14)]
    [False, True, True]
    """

    def __init__(
        self,
        threshold: float,
        slope: float,
        function: str = "logistic",
        guess: float = 0.0,
        lapse: float = 0.0,
        rng: np.random.Generator | int | None = None,
    ) -> None:
        self.params: dict[str, Any] = dict(
            threshold=threshold, slope=slope, function=function, guess=guess, lapse=lapse
        )
        psychometric(1.0, **self.params)  # bad parameters fail here, not at the first answer
        self.rng = np.random.default_rng(rng)

    def answer(self, x: float) -> bool:
        """A yes (True) or no at stimulus value ``x``."""
        return bool(self.rng.random() < psychometric(x, **self.params))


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

    Each answer is :meth:`Observer.answer` of an observer with these parameters: yes with
    probability :func:`~perceptlab.analysis.adaptive.psychometric.psychometric`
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
    >>> from perceptlab.analysis.adaptive.observers import simulate_observer
    >>> from perceptlab.analysis.adaptive.staircase import Staircase
    >>> stair = Staircase(grid=range(0, 21), start=15, stop_trials=30)
    >>> history = simulate_observer(stair, threshold=10, slope=1, rng=1)
    >>> len(history), history[0]
    (30, (15.0, True))
    >>> Staircase.from_history(history, grid=range(0, 21), start=15, stop_trials=30).stopped
    True
    """
    observer = Observer(threshold, slope, function, guess, lapse, rng)
    history: list[tuple[float, bool]] = []
    while procedure.value is not None and len(history) < max_trials:
        x = procedure.value
        yes = observer.answer(x)
        if isinstance(procedure, QuestPlus):
            procedure.update(x, yes)
        else:
            procedure.update(yes)
        history.append((x, yes))
    return history
