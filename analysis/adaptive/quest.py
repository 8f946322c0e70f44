"""QUEST+: Bayesian adaptive estimation of a psychometric function's parameters.

The posterior over a grid of parameters theta = (threshold, slope[, lapse]) starts uniform
and is multiplied by the likelihood of each answer, P(yes | x, theta) from
:func:`~perceptlab.analysis.adaptive.psychometric.psychometric`. The next stimulus is the grid
value x
minimising the expected entropy of the posterior after the answer,

    E[H | x] = sum_{r in yes, no} P(r | x) H(posterior | x, r),
    P(r | x) = sum_theta posterior(theta) P(r | x, theta),

computed for every x at once as ``-sum_theta A log A + P(r | x) log P(r | x)`` summed over r,
with A = posterior * P(r | x, theta) (unnormalised). Values of E[H] within 1e-9 (relative)
of the minimum are ties, broken towards the lowest x: a replay on another machine, whose
floating-point library may round the last bit differently, picks the same x.

Reference: Watson, A. B. (2017). QUEST+: A general multidimensional Bayesian adaptive
psychometric method. Journal of Vision 17(3):10, 1-27.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence

import numpy as np
from perceptlab.analysis.adaptive.psychometric import FUNCTIONS, psychometric
from scipy import special

_TIE = 1e-9
# An answer the psychometric function calls impossible at x (P(yes) rounds to 0 or 1 when the
# lapse is 0 and the slopes are steep) is a lapse in fact: it updates with this probability
# instead of making the posterior empty. A participant's answer must never be refused.
_FLOOR = 1e-9
# entries of P(yes | x, theta) at most: 16 MB. A replay builds the table on every request;
# 1e6 entries took 0.1 s to build and 0.03-0.08 s a selection on a loaded 2-core machine
MAX_TABLE = 2_000_000


class QuestPlus:
    """QUEST+ over a threshold x slope (x lapse) grid with a uniform prior.

    Parameters
    ----------
    grid : sequence of float
        The stimulus values x that may be presented (sorted and made unique here).
    thresholds, slopes : sequence of float
        The parameter grid of the prior (uniform over every combination).
    function : {"logistic", "normal", "weibull"}
    guess, lapse : float
        Guess and lapse rates of the psychometric function (fixed).
    stop_trials : int, optional
        Stop after this many trials.
    stop_sd : float, optional
        Stop once the posterior SD of the threshold is at most this.
    lapses : sequence of float, optional
        Estimate the lapse rate too, over these values (``lapse`` is then unused).

    References
    ----------
    Watson (2017), J. Vision 17(3):10. Wichmann & Hill (2001), Perception & Psychophysics
    63(8), 1293-1313 (why the lapse rate matters).

    Examples
    --------
    >>> from perceptlab.analysis.adaptive.quest import QuestPlus
    >>> q = QuestPlus(grid=[7, 8, 9, 10, 11, 12, 13], thresholds=[8, 9, 10, 11, 12],
    ...               slopes=[1, 2], stop_trials=3)
    >>> q.value  # the middle: every threshold is equally likely
    10.0
    >>> q.candidates  # after a yes or a no at 10
    (9.0, 11.0)
    >>> q.update(10.0, True); q.value
    9.0
    >>> est = q.estimate(); round(est["threshold"], 3), round(est["threshold_sd"], 3)
    (9.065, 1.061)
    >>> q.update(9.0, False); q.update(10.0, True); q.value, q.stopped
    (None, True)
    """

    def __init__(
        self,
        grid: Sequence[float],
        thresholds: Sequence[float],
        slopes: Sequence[float],
        function: str = "logistic",
        guess: float = 0.0,
        lapse: float = 0.0,
        stop_trials: int | None = None,
        stop_sd: float | None = None,
        lapses: Sequence[float] | None = None,
    ) -> None:
        if function not in FUNCTIONS:
            raise ValueError(f"function must be one of {FUNCTIONS}, not {function!r}")
        self.grid = np.unique(np.asarray(grid, dtype=float))
        axes = [np.unique(np.asarray(a, dtype=float)) for a in (thresholds, slopes)]
        axes.append(np.unique(np.asarray(lapses if lapses is not None else [lapse], float)))
        for name, a in zip(
            ("grid", "thresholds", "slopes", "lapses"), [self.grid, *axes], strict=True
        ):
            if a.size == 0 or not np.all(np.isfinite(a)):
                raise ValueError(f"{name} must hold at least one finite value")
        if np.any(axes[1] <= 0):
            raise ValueError("slopes must be > 0")
        if function == "weibull" and (np.any(axes[0] <= 0) or np.any(self.grid <= 0)):
            raise ValueError("the weibull function needs thresholds and x > 0")
        if not (0 <= guess < 1 and np.all(axes[2] >= 0) and np.all(guess + axes[2] < 1)):
            raise ValueError("guess and lapse must be in [0, 1) with guess + lapse < 1")
        for name, stop in (("stop_trials", stop_trials),):
            if stop is not None and (int(stop) != stop or stop < 1):
                raise ValueError(f"{name} must be a whole number >= 1, not {stop}")
        if stop_sd is not None and not stop_sd > 0:
            raise ValueError(f"stop_sd must be > 0, not {stop_sd}")
        self.function, self.guess = function, float(guess)
        self.stop_trials, self.stop_sd = stop_trials, stop_sd
        self.estimates_lapse = lapses is not None
        size = self.grid.size * axes[0].size * axes[1].size * axes[2].size
        if size > MAX_TABLE:
            raise ValueError(
                f"the likelihood table (stimulus values x thresholds x slopes x lapses) would "
                f"have {size} entries, more than {MAX_TABLE}: use coarser grids"
            )
        t, s, lam = (a.ravel() for a in np.meshgrid(*axes, indexing="ij"))
        self._params = {"threshold": t, "slope": s, "lapse": lam}
        self._like = self._likelihood(self.grid)  # X x parameters: P(yes | x, theta)
        self._log_post = np.zeros(t.size)
        self._post = np.full(t.size, 1.0 / t.size)
        self.trials: list[tuple[float, bool]] = []
        self._next: float | None = None  # selected on first use (a replay selects once)

    @classmethod
    def from_history(cls, history: Iterable[tuple[float, bool]], **params) -> QuestPlus:
        """The procedure after replaying the (x, yes) pairs of ``history``.

        Examples
        --------
        >>> from perceptlab.analysis.adaptive.quest import QuestPlus
        >>> params = dict(grid=[7, 8, 9, 10, 11, 12, 13], thresholds=[8, 9, 10, 11, 12],
        ...               slopes=[1, 2])
        >>> QuestPlus.from_history([(10.0, True), (9.0, False)], **params).value
        10.0
        """
        quest = cls(**params)
        for x, yes in history:
            quest.update(x, yes)
        return quest

    def _likelihood(self, x: np.ndarray) -> np.ndarray:
        p = self._params
        f = psychometric(x[:, None], p["threshold"], p["slope"], self.function)
        return self.guess + (1.0 - self.guess - p["lapse"]) * f

    def _select(self, post: np.ndarray) -> float:
        """The x of minimum expected posterior entropy (lowest x among ties)."""
        a = self._like * post
        b = post - a  # (1 - P(yes | x, theta)) * posterior
        p_yes = a.sum(1)
        p_no = b.sum(1)
        expected = (
            -special.xlogy(a, a).sum(1)
            - special.xlogy(b, b).sum(1)
            + special.xlogy(p_yes, p_yes)
            + special.xlogy(p_no, p_no)
        )
        best = expected.min()
        return float(self.grid[np.flatnonzero(expected <= best + _TIE * max(1.0, abs(best)))[0]])

    def _posterior_after(self, x: float, yes: bool) -> tuple[np.ndarray, np.ndarray]:
        hit = np.flatnonzero(np.isclose(self.grid, x, rtol=0, atol=1e-9))
        like = self._like[hit[0]] if hit.size else self._likelihood(np.array([float(x)]))[0]
        like = np.clip(like, _FLOOR, 1.0 - _FLOOR)
        log_post = self._log_post + np.log(like if yes else 1.0 - like)
        post = np.exp(log_post - log_post.max())
        return log_post, post / post.sum()

    def _stops(self, post: np.ndarray, n_trials: int) -> bool:
        if self.stop_trials is not None and n_trials >= self.stop_trials:
            return True
        return self.stop_sd is not None and self._moments(post)["threshold_sd"] <= self.stop_sd

    @property
    def stopped(self) -> bool:
        """True once a stopping rule is met."""
        return self._stops(self._post, len(self.trials))

    @property
    def value(self) -> float | None:
        """The x to present next; None once stopped."""
        if self.stopped:
            return None
        if self._next is None:
            self._next = self._select(self._post)
        return self._next

    def update(self, x: float, yes: bool) -> None:
        """Multiply the posterior by the likelihood of answer ``yes`` at ``x``."""
        if self.stopped:
            raise ValueError("the procedure has stopped: it takes no more answers")
        self._log_post, self._post = self._posterior_after(x, bool(yes))
        self.trials.append((float(x), bool(yes)))
        self._next = None

    def after(self, yes: bool) -> float | None:
        """The value after answering ``yes`` at :attr:`value`, without changing state."""
        if self.value is None:
            return None
        _, post = self._posterior_after(self.value, yes)
        return None if self._stops(post, len(self.trials) + 1) else self._select(post)

    @property
    def candidates(self) -> tuple[float, ...]:
        """The distinct values :attr:`value` can take after the next answer (sorted).

        The value after a yes and after a no at :attr:`value`, for rendering ahead; a branch
        that stops gives no value. Empty once stopped.
        """
        values = {value for yes in (True, False) if (value := self.after(yes)) is not None}
        return tuple(sorted(values))

    def _moments(self, post: np.ndarray) -> dict[str, float]:
        out = {}
        names = ["threshold", "slope"] + (["lapse"] if self.estimates_lapse else [])
        for name in names:
            v = self._params[name]
            mean = float(post @ v)
            out[name] = mean
            out[f"{name}_sd"] = float(np.sqrt(max(post @ (v - mean) ** 2, 0.0)))
        return out

    def estimate(self) -> dict[str, float]:
        """Posterior means and SDs: ``threshold``, ``threshold_sd``, ``slope``, ``slope_sd``
        (and ``lapse``, ``lapse_sd`` when the lapse rate is estimated)."""
        return self._moments(self._post)
