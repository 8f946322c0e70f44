"""Blink–smile timing (thesis Ch5): blink events, distances to smile onset/offset, surrogate
blink series from shuffled inter-blink intervals, paired t-tests with Cohen's d.
(Placing blinks in a smile animation by the thesis's guideline is
:func:`perceptlab.stimuli.models.placement.place_blinks`.)

Notes
-----
Blink events (Ch5 §5.2.1) are local minima of the inter-eyelid distance; here a minimum counts
when its prominence is at least ``min_depth`` × the signal's median (i.e. the eye at least that
far closed) and minima closer than ``min_separation`` frames keep the deepest one.

Screening (Ch5 §5.2): "Criteria for further inclusion were (a) at least 30 seconds of video data
before and after the smile (approximately 1 minute of data), (b) absence of facial occlusion, and
(c) absence of image artifacts ... Similar to Nakano and Kitazawa, we excluded from the results
participants whose mean blink rate was greater than one standard deviation from the mean" (27
videos met the criteria, 22 remained). :func:`screen_participants` runs (a) and the blink-rate
step; (b) and (c) are judged by eye, so leave such videos out before calling it. The thesis
leaves these choices open; here they are, each a parameter:

- (a) counts the frames before the onset and after the offset, each at least 30 s
  (``min_context_s``), rather than one minute in total;
- the blink rate is blinks per minute over the whole video (``SmileEvents.n_frames`` at ``fps``),
  smile included;
- mean and SD are over the videos that passed (a), the SD with ``ddof=1``;
- "greater than one standard deviation from the mean" is read as a distance, in either direction
  (``side="both"``, ``k_sd=1``). ``side="above"`` drops only the frequent blinkers; the thesis's
  count (5 of 27 excluded) is nearer to one side of a normal distribution (16 %) than to both
  (32 %), so this reading is a choice, not a fact.

Distances (Ch5 §5.2.2), in frames: for an event at frame e, ``before = b⁻ − e`` with b⁻ the last
blink at or before e (≤ 0) and ``after = b⁺ − e`` with b⁺ the first blink after e (> 0); NaN if
there is none.

Expected values (Nakano & Kitazawa, 2010): for each participant, 1000 surrogate blink series that
keep the first blink and the multiset of inter-blink intervals (IBIs) but reorder the IBIs at
random; the expected distance is the mean over the surrogates (NaNs ignored).

Tests (Ch5 §5.3): two-tailed paired t-tests (``scipy.stats.ttest_rel``) of measured vs expected
distances over participants, for onset/offset × before/after, with Cohen's d from the pooled SD,
``d = (M_measured − M_expected) / sqrt((SD_measured² + SD_expected²) / 2)``.

References
----------
Nakano, T., Kitazawa, S. (2010). Eyeblink entrainment at breakpoints of speech. Experimental Brain
Research 205(4). Trutoiu, L. C., Hodgins, J. K., Cohn, J. F. (2013). The temporal connection
between smiles and blinks. IEEE FG. Thesis Ch5.

Examples
--------
>>> event_distances(np.array([10, 50, 90]), 60)
(-10.0, 30.0)
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import pandas as pd
from scipy import stats
from scipy.signal import find_peaks

MEASURES = ("onset_before", "onset_after", "offset_before", "offset_after")


def blink_events(
    distance: np.ndarray, *, min_depth: float = 0.5, min_separation: int = 5
) -> np.ndarray:
    """Frames of blinks (inter-eyelid distance minima) in one participant's signal.

    Parameters
    ----------
    distance : numpy.ndarray
        Inter-eyelid distance per frame (Ch5: 30 fps video).
    min_depth : float
        Minimum prominence of a blink as a fraction of the median distance.
    min_separation : int
        Minimum frames between two blinks.

    Returns
    -------
    numpy.ndarray
        Sorted frame indices of the blinks' closed frames.
    """
    d = np.asarray(distance, dtype=float)
    if d.ndim != 1 or len(d) < 3:
        raise ValueError(f"distance: expected a 1-D signal of >= 3 frames, got {d.shape}")
    if not 0 < min_depth <= 1:
        raise ValueError(f"min_depth: must be in (0, 1], got {min_depth}")
    peaks, _ = find_peaks(
        -d, prominence=min_depth * float(np.median(d)), distance=max(int(min_separation), 1)
    )
    return peaks


def event_distances(blinks: np.ndarray, event: float) -> tuple[float, float]:
    """(before, after) distances in frames from ``event`` to the nearest blinks (NaN if none)."""
    b = np.sort(np.asarray(blinks, dtype=float))
    earlier, later = b[b <= event], b[b > event]
    before = float(earlier[-1] - event) if len(earlier) else float("nan")
    after = float(later[0] - event) if len(later) else float("nan")
    return before, after


def surrogate_blinks(blinks: np.ndarray, rng: np.random.Generator, n: int = 1000) -> np.ndarray:
    """``n`` surrogate series (n × len(blinks)): the first blink, then the IBIs reordered."""
    b = np.sort(np.asarray(blinks, dtype=float))
    if len(b) < 2:
        return np.tile(b, (n, 1))
    ibis = np.diff(b)
    order = np.argsort(rng.random((n, len(ibis))), axis=1)
    return b[0] + np.concatenate([np.zeros((n, 1)), np.cumsum(ibis[order], axis=1)], axis=1)


def _distances(blinks: np.ndarray, onset: float, offset: float) -> dict[str, float]:
    ob, oa = event_distances(blinks, onset)
    fb, fa = event_distances(blinks, offset)
    return {"onset_before": ob, "onset_after": oa, "offset_before": fb, "offset_after": fa}


@dataclass(frozen=True)
class SmileEvents:
    """One participant's blinks (frames) and smile onset and offset (frames).

    ``n_frames`` (the video's length) and ``fps`` are needed by :func:`screen_participants`
    only.
    """

    participant: str
    blinks: np.ndarray
    onset: float
    offset: float
    n_frames: int | None = None
    fps: float = 30.0

    @property
    def blink_rate(self) -> float:
        """Blinks per minute over the whole video."""
        if self.n_frames is None or self.n_frames < 1:
            raise ValueError(f"n_frames: participant {self.participant!r} has no video length")
        return 60.0 * len(self.blinks) * self.fps / self.n_frames


def screen_participants(
    events: Sequence[SmileEvents],
    *,
    min_context_s: float = 30.0,
    k_sd: float = 1.0,
    side: str = "both",
) -> tuple[list[SmileEvents], pd.DataFrame]:
    """Ch5's inclusion and exclusion steps: enough video around the smile, typical blink rate.

    Parameters
    ----------
    events : sequence of SmileEvents
        One per video, with ``n_frames`` and ``fps``.
    min_context_s : float
        Seconds of video needed before the onset and after the offset (30, criterion (a)).
    k_sd : float
        Blink rates more than ``k_sd`` sample SDs from the mean are excluded (1).
    side : {"both", "above"}
        Exclude rates that far on either side of the mean, or only above it.

    Returns
    -------
    (kept, report)
        The events that pass both steps, and a tidy table with one row per participant:
        ``participant, blink_rate, context_before_s, context_after_s, step, kept, reason``
        (``step`` is ``inclusion`` or ``blink_rate`` for those left out, empty for the kept).

    Examples
    --------
    >>> ev = [SmileEvents(f"p{i}", np.arange(0, 1800, 60 + 20 * (i == 0)), 900.0, 980.0,
    ...                   n_frames=1900) for i in range(5)]
    >>> kept, report = screen_participants(ev)
    >>> [e.participant for e in kept], report.loc[0, "step"]
    (['p1', 'p2', 'p3', 'p4'], 'blink_rate')
    """
    if side not in ("both", "above"):
        raise ValueError(f"side: must be 'both' or 'above', got {side!r}")
    if k_sd <= 0 or min_context_s < 0:
        raise ValueError(
            f"k_sd/min_context_s: need k_sd > 0 and min_context_s >= 0, got {k_sd}, {min_context_s}"
        )
    rows = []
    for ev in events:
        if ev.n_frames is None:
            raise ValueError(f"n_frames: participant {ev.participant!r} has no video length")
        before = ev.onset / ev.fps
        after = (ev.n_frames - 1 - ev.offset) / ev.fps
        ok = before >= min_context_s and after >= min_context_s
        rows.append(
            {
                "participant": ev.participant,
                "blink_rate": ev.blink_rate,
                "context_before_s": before,
                "context_after_s": after,
                "step": "" if ok else "inclusion",
                "kept": ok,
                "reason": "" if ok else f"less than {min_context_s:g} s of video before or after",
            }
        )
    report = pd.DataFrame(
        rows,
        columns=[
            "participant",
            "blink_rate",
            "context_before_s",
            "context_after_s",
            "step",
            "kept",
            "reason",
        ],
    )
    included = report["kept"].to_numpy(bool)
    rates = report.loc[included, "blink_rate"]
    if len(rates) >= 2:
        mean, sd = float(rates.mean()), float(rates.std(ddof=1))
        dist = report["blink_rate"] - mean
        far = (dist.abs() if side == "both" else dist) > k_sd * sd
        out = included & far.to_numpy(bool)
        report.loc[out, "step"] = "blink_rate"
        report.loc[out, "kept"] = False
        report.loc[out, "reason"] = (
            f"blink rate more than {k_sd:g} SD from the mean ({mean:.1f} ± {sd:.1f} per minute)"
        )
    kept_ids = set(report.loc[report["kept"], "participant"])
    return [ev for ev in events if ev.participant in kept_ids], report


def measured_and_expected(
    events: Sequence[SmileEvents], *, n_surrogates: int = 1000, seed: int = 0
) -> pd.DataFrame:
    """Per participant × measure: the measured distance and its surrogate expectation.

    Returns
    -------
    pandas.DataFrame
        Columns ``participant, measure, measured, expected`` (frames), one row per participant
        and measure of :data:`MEASURES`.
    """
    if n_surrogates < 1:
        raise ValueError(f"n_surrogates: must be >= 1, got {n_surrogates}")
    rng = np.random.default_rng(seed)
    rows = []
    for ev in events:
        if ev.offset < ev.onset:
            raise ValueError(f"offset: participant {ev.participant!r} ends before onset")
        measured = _distances(ev.blinks, ev.onset, ev.offset)
        surrogates = surrogate_blinks(ev.blinks, rng, n_surrogates)
        sims = pd.DataFrame([_distances(s, ev.onset, ev.offset) for s in surrogates])
        for m in MEASURES:
            expected = float(np.nanmean(sims[m])) if sims[m].notna().any() else float("nan")
            rows.append(
                {
                    "participant": ev.participant,
                    "measure": m,
                    "measured": measured[m],
                    "expected": expected,
                }
            )
    return pd.DataFrame(rows, columns=["participant", "measure", "measured", "expected"])


def cohens_d(a: np.ndarray, b: np.ndarray) -> float:
    """Cohen's d of ``a − b`` with the pooled SD ``sqrt((SD_a² + SD_b²) / 2)``."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    pooled = np.sqrt((a.var(ddof=1) + b.var(ddof=1)) / 2.0)
    return float((a.mean() - b.mean()) / pooled) if pooled > 0 else float("nan")


def timing_tests(table: pd.DataFrame) -> pd.DataFrame:
    """Paired t-tests (two-tailed) of measured vs expected per measure, with Cohen's d.

    Participants with a NaN in a measure are left out of that measure's test (``n`` says how
    many remain).
    """
    out = []
    for m in MEASURES:
        sub = table[table["measure"] == m].dropna(subset=["measured", "expected"])
        n = len(sub)
        if n >= 2:
            res = stats.ttest_rel(sub["measured"], sub["expected"])
            t, p = float(res.statistic), float(res.pvalue)
            d = cohens_d(sub["measured"].to_numpy(), sub["expected"].to_numpy())
        else:
            t = p = d = float("nan")
        out.append(
            {
                "measure": m,
                "n": n,
                "measured_mean": sub["measured"].mean(),
                "expected_mean": sub["expected"].mean(),
                "t": t,
                "df": n - 1,
                "p": p,
                "cohens_d": d,
            }
        )
    return pd.DataFrame(out)


def blink_smile_timing(
    events: Sequence[SmileEvents] | Mapping[str, SmileEvents],
    *,
    n_surrogates: int = 1000,
    seed: int = 0,
) -> pd.DataFrame:
    """Ch5's whole analysis: :func:`measured_and_expected` then :func:`timing_tests`."""
    items = list(events.values()) if isinstance(events, Mapping) else list(events)
    return timing_tests(measured_and_expected(items, n_surrogates=n_surrogates, seed=seed))
