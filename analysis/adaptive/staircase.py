"""Transformed up-down staircases (Levitt 1971) on a grid of allowed stimulus values.

"Yes" is the answer whose probability rises with x. The track moves x down one step after
``down`` consecutive yes and up one step after ``up`` consecutive no; with up = 1 it
converges to the x where P(yes) = 0.5 ** (1 / down) (1-up-1-down: 50 %, 1-up-2-down: 70.7 %,
1-up-3-down: 79.4 %).

Reference: Levitt, H. (1971). Transformed up-down methods in psychoacoustics. Journal of the
Acoustical Society of America 49(2B), 467-477.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence

import numpy as np


class Staircase:
    """A transformed up-down staircase; replaying the same answers gives the same track.

    Rules, in the order they apply to an answer at the current value x:

    1. A yes extends the run of yes (and ends a run of no), a no the other way round. A run
       of ``down`` yes asks for a step down, a run of ``up`` no for a step up; the run then
       starts afresh.
    2. A step whose direction is opposite to the previous step is a **reversal**; its x (the
       value of the trial that turned the track) is appended to :attr:`reversals`. Levitt's
       reversals are direction changes of the track, so steps in the same direction, or
       answers that ask for no step, never count.
    3. The step size is ``steps[r]``, r the number of reversals so far counting the one
       this step makes (so the step that makes the first reversal is already ``steps[1]``);
       the last size repeats.
    4. The new value is x -/+ step **snapped to the nearest grid value** (the lower one on a
       tie) and clamped to the grid's ends; a step that would snap back onto x moves one grid
       value, so the track always moves unless it is at an end of the grid. At an end a
       step keeps x but still counts as a step in its direction (for rule 2).
    5. The staircase stops once it has ``stop_reversals`` reversals or ``stop_trials`` trials
       (whichever comes first); then :attr:`value` is None.

    Parameters
    ----------
    grid : sequence of float
        The values x may take (sorted and made unique here).
    start : float
        The first value, snapped to the grid.
    up, down : int
        Consecutive no (yes) that move x up (down) one step.
    steps : sequence of float
        Step sizes in x's units after 0, 1, ... reversals; the last repeats.
    stop_reversals, stop_trials : int, optional
        Stopping rules; with neither the staircase runs until told otherwise.

    References
    ----------
    Levitt (1971), J. Acoust. Soc. Am. 49(2B), 467-477.

    Examples
    --------
    A 1-up-2-down staircase from 10 in steps of 1, then 0.5 after the first reversal:

    >>> from perceptlab.analysis.adaptive.staircase import Staircase
    >>> s = Staircase(grid=[7, 7.5, 8, 8.5, 9, 9.5, 10, 10.5, 11], start=10, down=2,
    ...               steps=[1, 0.5], stop_reversals=3)
    >>> for yes in [True, True, True, True, False, True, True]:
    ...     s.update(yes)
    >>> [x for x, _ in s.trials]
    [10.0, 10.0, 9.0, 9.0, 8.0, 8.5, 8.5]
    >>> s.reversals, s.value, s.stopped
    ([8.0, 8.5], 8.0, False)
    >>> s.candidates  # a yes keeps x; a no would be the third reversal, which stops
    (8.0,)
    >>> s.update(True); s.candidates
    (7.5,)
    >>> s.update(False); s.reversals, s.value, s.stopped
    ([8.0, 8.5, 8.0], None, True)
    >>> s.estimate(), s.estimate(last=2)
    (8.166666666666666, 8.25)
    """

    def __init__(
        self,
        grid: Sequence[float],
        start: float,
        up: int = 1,
        down: int = 1,
        steps: Sequence[float] = (1,),
        stop_reversals: int | None = None,
        stop_trials: int | None = None,
    ) -> None:
        self.grid = np.unique(np.asarray(grid, dtype=float))
        if self.grid.size == 0 or not np.all(np.isfinite(self.grid)):
            raise ValueError("grid must hold at least one finite value")
        if int(up) != up or int(down) != down or up < 1 or down < 1:
            raise ValueError(f"up ({up}) and down ({down}) must be whole numbers >= 1")
        steps = [float(s) for s in steps]
        if not steps or any(not s > 0 for s in steps):
            raise ValueError(f"steps must be one or more positive sizes, not {steps}")
        for name, stop in (("stop_reversals", stop_reversals), ("stop_trials", stop_trials)):
            if stop is not None and (int(stop) != stop or stop < 1):
                raise ValueError(f"{name} must be a whole number >= 1, not {stop}")
        self.up, self.down, self.steps = int(up), int(down), tuple(steps)
        self.stop_reversals, self.stop_trials = stop_reversals, stop_trials
        self._index = self._snap(float(start))
        self._direction = 0  # -1 down, +1 up, 0 before the first step
        self._run = 0  # > 0: consecutive yes, < 0: consecutive no
        self.reversals: list[float] = []
        self.trials: list[tuple[float, bool]] = []

    @classmethod
    def from_history(cls, history: Iterable, **params) -> Staircase:
        """The staircase after replaying ``history``: answers, or (x, yes) pairs.

        With pairs, each x must be the value the staircase would have presented (the track is
        a function of the answers): a mismatch means the history belongs to other parameters
        and raises ValueError.

        Examples
        --------
        >>> from perceptlab.analysis.adaptive.staircase import Staircase
        >>> params = dict(grid=[1, 2, 3, 4, 5], start=3, stop_trials=10)
        >>> Staircase.from_history([True, False, False], **params).value
        4.0
        >>> Staircase.from_history([(3, True), (2, False), (3, False)], **params).value
        4.0
        >>> Staircase.from_history([(3, True), (3, False)], **params)  # doctest: +ELLIPSIS
        Traceback (most recent call last):
        ...
        ValueError: trial 1: x = 3 was presented but this staircase gives 2.0: ...
        """
        stair = cls(**params)
        for i, item in enumerate(history):
            if isinstance(item, tuple | list):
                x, yes = item
                if stair.value is None or not np.isclose(float(x), stair.value):
                    raise ValueError(
                        f"trial {i}: x = {x} was presented but this staircase gives "
                        f"{stair.value}: the history does not belong to these parameters"
                    )
            else:
                yes = item
            stair.update(yes)
        return stair

    def _snap(self, x: float) -> int:
        return int(np.argmin(np.abs(self.grid - x)))  # first (lower) index on a tie

    @property
    def stopped(self) -> bool:
        """True once a stopping rule is met."""
        return (self.stop_reversals is not None and len(self.reversals) >= self.stop_reversals) or (
            self.stop_trials is not None and len(self.trials) >= self.stop_trials
        )

    @property
    def value(self) -> float | None:
        """The x to present next; None once stopped."""
        return None if self.stopped else float(self.grid[self._index])

    def update(self, yes: bool) -> None:
        """Record the answer to the trial at :attr:`value` and move the track."""
        if self.stopped:
            raise ValueError("the staircase has stopped: it takes no more answers")
        x = float(self.grid[self._index])
        yes = bool(yes)
        self.trials.append((x, yes))
        self._run = max(self._run, 0) + 1 if yes else min(self._run, 0) - 1
        if self._run >= self.down:
            direction = -1
        elif -self._run >= self.up:
            direction = 1
        else:
            return
        self._run = 0
        if self._direction and direction != self._direction:
            self.reversals.append(x)
        self._direction = direction
        step = self.steps[min(len(self.reversals), len(self.steps) - 1)]
        target = self._snap(x + direction * step)
        if target == self._index:  # the step is below the grid's resolution
            target = self._index + direction
        self._index = min(max(target, 0), self.grid.size - 1)

    @property
    def candidates(self) -> tuple[float, ...]:
        """The distinct values :attr:`value` can take after the next answer (sorted).

        For rendering ahead; a branch that stops the staircase gives no value. Empty once
        stopped.
        """
        if self.stopped:
            return ()
        out = set()
        for yes in (True, False):
            value = self.after(yes)
            if value is not None:
                out.add(value)
        return tuple(sorted(out))

    def after(self, yes: bool) -> float | None:
        """The value after answering ``yes`` at the current value, without changing state."""
        twin = Staircase.__new__(Staircase)
        twin.__dict__.update(self.__dict__)
        twin.reversals, twin.trials = list(self.reversals), list(self.trials)
        twin.update(yes)
        return twin.value

    def estimate(self, last: int | None = None) -> float | None:
        """Levitt's estimate: the mean x of the last ``last`` reversals (all if None).

        Levitt (1971) averages the reversal points after the first few, and an even number
        of them (so that peaks and valleys balance). None without reversals.
        """
        chosen = self.reversals if last is None else self.reversals[-last:] if last > 0 else []
        return float(np.mean(chosen)) if chosen else None


def track_reversals(x: Sequence[float]) -> list[float]:
    """The reversal values of an x track: the x where its direction of change turns.

    Repeated values (trials that moved nothing) are skipped, so this recovers a staircase's
    :attr:`Staircase.reversals` from its presented values, except for reversals at an end of
    the grid, where the track could not move.

    Examples
    --------
    >>> from perceptlab.analysis.adaptive.staircase import track_reversals
    >>> track_reversals([10, 10, 9, 9, 8, 8.5, 8.5, 8, 8, 9])
    [8.0, 8.5, 8.0]
    """
    values = np.asarray(x, dtype=float)
    out: list[float] = []
    direction = 0
    for prev, cur in zip(values[:-1], values[1:], strict=True):
        if cur == prev:
            continue
        d = 1 if cur > prev else -1
        if direction and d != direction:
            out.append(float(prev))
        direction = d
    return out
