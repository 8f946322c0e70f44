"""Blinks: segmentation of inter-eyelid distance signals, FC/NC normalisation, blink curves.

Notes
-----
Segmentation follows Ch2 §2.2.3 "Real profiles":

1. a zero-phase 10-frame filter (a 10-tap moving average run forward and backward,
   ``scipy.signal.filtfilt``);
2. local minima of the filtered distance;
3. for each minimum m the baseline is the mean distance over m ± 100 frames; searching backward
   (start) and forward (end) from m, at most 300 frames, the first frame whose gradient (change
   between consecutive values, averaged over 10 frames, absolute value) is below 0.1 and whose
   distance is above the baseline is the blink's start / end. The averaging window is the one
   outside the blink: the 10 frames before a start candidate, the 10 after an end candidate.

The filter moves what it smooths: run forward and backward, the 10-tap mean is a 19-tap triangle,
which lets a sharp closing begin up to 9 frames early and drags an asymmetric minimum (fast
closing, slow opening) towards the opening (on planted blinks: starts 3–4 frames early, minima
1–5 frames late at 300 fps). The filtered signal therefore only finds the blinks (minima, depth,
baseline); the three keys are then placed on the unfiltered signal, where the filter cannot have
moved them: the minimum is the apex of a two-sided parabola (one curvature per phase) fitted by
least squares to the ±20 frames around the filtered minimum, and the start and end criteria
above are applied to the unfiltered distance, whose 10-frame averaged gradient already averages
tracking noise down (its SD is ``σ √2 / 10`` for white noise of SD σ). On planted blinks this
puts every key within ±2 frames at 300 fps (``tests/stimuli/models/test_blinks.py``).

The thesis removed false positives by visual inspection; here a minimum counts as a blink only if
it lies below ``(1 - min_depth) × baseline`` (default: at least half closed), and overlapping
candidates keep the deepest one. The 0.1 threshold is in distance units per frame of the signal,
as in the thesis (its signal was in image pixels at 300 fps): rescale it for other units.

Normalisation (Ch2 §2.3.1): closure ``w = 1 - d / d_open`` with ``d_open`` the open distance,
interpolated linearly from the blink's start to its end (so ``w`` is 0 at both ends even when the
open level drifts); naturally closed (NC) keeps ``w`` (a blink that does not reach zero
distance does not reach 1), fully closed (FC) divides by its maximum so the eye closes fully.

Rendering (Ch2 §2.3.1): curves are made at 300 fps and brought to 30 fps either with motion blur
(the mean of the 10 frames centred on each output frame, offsets -5 … +4) or without (every 10th
frame), see :func:`downsample`; the renderer applies the same operation to images.

Exemplars (Ch2 §2.3.1): "Twenty eye blinks were randomly selected from the set of real blinks.
Similarly, twenty eye blinks were selected for duration and closing amplitude from a set of 100
eye blinks randomly generated with the PCA model", generated profiles with negative values
eliminated. :func:`exemplars` does this with a stored seed: recorded exemplar k is the k-th of a
random permutation of the recorded blinks; 100 profiles are drawn from the model (coefficients
uniform within ±1 SD), the invalid ones dropped, and model exemplar k is the unused pool member
nearest to recorded exemplar k in duration and closing amplitude (each standardised by the
recorded blinks' SD), so the two sets match blink for blink. The thesis does not say how it
selected "for duration and closing amplitude"; matching the random real selection is this
package's choice.

A blink "of N frames" at 30 fps spans N frames from its start to its end key inclusive:
``10 (N - 1) + 1`` frames at 300 fps (Figure 2.8: 61 and 101 frames are the 7- and 11-frame
blinks). Its closed frame is snapped to a 30 fps frame so that a fully closed blink without blur
shows a fully closed frame: closing takes the exemplar's closing fraction of the N - 1 intervals,
rounded to whole frames (3 of 8 for a 9-frame model blink), at most ``floor(N) - 2`` of them.
N may be any multiple of 0.1 (drawn at 300 fps, 7.5 frames are 66 drawn frames): opening then
takes the fraction, so a blink closes on a frame and ends between two, and a 7.5-frame blink lies
between the 7- and 8-frame ones in closure duration. SL and SL-ease keep their apex at
(N - 1) / 2. Whole N give the curves they gave before fractions were allowed.

References
----------
Trutoiu, L. C., Carter, E. J., Matthews, I., Hodgins, J. K. (2011). Modeling and animating eye
blinks. ACM Transactions on Applied Perception 8(3). Thesis Ch2 §2.2.3, §2.3.

Examples
--------
>>> import numpy as np
>>> t = np.arange(3000)
>>> d = 10 - 9.5 * np.exp(-((t - 1500) / 20.0) ** 2)
>>> [(b.start < 1500 < b.end) for b in find_blinks(d)]
[True]
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np
from perceptlab.stimuli.models.pca_profile import PCAProfileModel
from perceptlab.stimuli.models.profiles import ease_profile, linear_profile, retime
from scipy.signal import filtfilt

PROFILES = ("model", "real", "SL", "AL", "SL-ease", "AL-ease")
"""Blink profile names (Ch2 §2.2.3): data-driven, recorded, and the four textbook curves."""

DURATIONS = (7, 9, 11, 13)
"""Blink durations of Ch2 Exp2, in frames at 30 fps."""

Amplitude = Literal["FC", "NC"]


@dataclass(frozen=True)
class Blink:
    """One segmented blink: frame indices of its start, closed (minimum) and end frames."""

    start: int
    minimum: int
    end: int

    @property
    def closing(self) -> int:
        """Closing duration in frame intervals."""
        return self.minimum - self.start

    @property
    def opening(self) -> int:
        """Opening duration in frame intervals."""
        return self.end - self.minimum


def smooth(signal: np.ndarray, window: int = 10) -> np.ndarray:
    """Zero-phase moving average: a ``window``-tap mean filtered forward and backward."""
    signal = np.asarray(signal, dtype=float)
    if window <= 1:
        return signal.copy()
    b = np.ones(window) / window
    return filtfilt(b, [1.0], signal, padlen=min(3 * window, len(signal) - 1))


def _averaged_gradient(x: np.ndarray, window: int) -> tuple[np.ndarray, np.ndarray]:
    """|mean gradient| over the window ending at each frame and over the one starting there.

    The start of a blink is tested on the window before it and the end on the window after it,
    so "over the given window the distance is constant" refers to the open eye, not the blink.
    """
    pad = np.concatenate([np.full(window, x[0]), x, np.full(window, x[-1])])
    n = len(x)
    before = np.abs(pad[window : window + n] - pad[0:n]) / window
    after = np.abs(pad[2 * window : 2 * window + n] - pad[window : window + n]) / window
    return before, after


def find_blinks(
    distance: np.ndarray,
    *,
    window: int = 10,
    gradient_threshold: float = 0.1,
    baseline_half: int = 100,
    search: int = 300,
    min_depth: float = 0.5,
) -> list[Blink]:
    """Segment blinks in an inter-eyelid distance signal (Ch2 §2.2.3).

    Parameters
    ----------
    distance : numpy.ndarray
        Inter-eyelid distance per frame (the thesis: 300 fps, pixels).
    window : int
        Length of the zero-phase filter and of the gradient average (10).
    gradient_threshold : float
        Averaged-gradient limit for the start and end frames (0.1, distance units per frame).
    baseline_half : int
        Half-width of the baseline window around each minimum (100 frames).
    search : int
        How far to search for the start and end (300 frames each way).
    min_depth : float
        A minimum is a blink candidate only if below ``(1 - min_depth) × baseline``.

    Returns
    -------
    list of Blink
        In time order, non-overlapping; minima without a start or end in range are dropped.
    """
    raw = np.asarray(distance, dtype=float)
    d = smooth(raw, window)
    n = len(d)
    if n < 3:
        return []
    before, after = _averaged_gradient(raw, window)
    inner = np.arange(1, n - 1)
    minima = inner[(d[inner] < d[inner - 1]) & (d[inner] <= d[inner + 1])]
    found: list[Blink] = []
    for m0 in sorted(minima, key=lambda i: d[i]):
        base = d[max(0, m0 - baseline_half) : m0 + baseline_half + 1].mean()
        if d[m0] > (1.0 - min_depth) * base:
            continue
        m = _apex(raw, int(m0), 2 * window)
        lo = max(0, m - search)
        back = np.flatnonzero(((before < gradient_threshold) & (raw > base))[lo:m][::-1])
        ahead = np.flatnonzero(
            ((after < gradient_threshold) & (raw > base))[m + 1 : m + search + 1]
        )
        if len(back) == 0 or len(ahead) == 0:
            continue
        blink = Blink(int(m - 1 - back[0]), int(m), int(m + 1 + ahead[0]))
        if all(blink.end < b.start or blink.start > b.end for b in found):
            found.append(blink)
    return sorted(found, key=lambda b: b.start)


def _apex(raw: np.ndarray, m: int, reach: int) -> int:
    """Frame of the minimum of ``raw`` near ``m``: the apex of a two-sided parabola.

    ``raw[t] ≈ a + b_1 (t − t0)²`` before ``t0`` and ``a + b_2 (t − t0)²`` after it, fitted by
    least squares over ``m ± reach`` for every ``t0`` within ``m ± reach / 2``; the ``t0`` with
    the smallest residual wins. Unlike the raw minimum it is not thrown about by noise on a flat
    bottom, and unlike the filtered minimum it is not pulled towards the slower phase.
    """
    t = np.arange(max(0, m - reach), min(len(raw), m + reach + 1))
    y = raw[t]
    best, best_sse = m, np.inf
    for t0 in range(max(int(t[0]) + 2, m - reach // 2), min(int(t[-1]) - 1, m + reach // 2 + 1)):
        dt2 = (t - t0).astype(float) ** 2
        X = np.stack([np.ones(len(t)), np.where(t < t0, dt2, 0.0), np.where(t >= t0, dt2, 0.0)], 1)
        coef, *_ = np.linalg.lstsq(X, y, rcond=None)
        sse = float(np.sum((X @ coef - y) ** 2))
        if sse < best_sse:
            best, best_sse = t0, sse
    return best


def closure(distance: np.ndarray, blink: Blink, amplitude: Amplitude = "NC") -> np.ndarray:
    """Closure ``w`` (0 open … 1 closed) of one blink, normalised FC or NC.

    Raises
    ------
    ValueError
        Naming ``amplitude`` if it is not ``"FC"`` or ``"NC"``.
    """
    segment = np.asarray(distance, dtype=float)[blink.start : blink.end + 1]
    d_open = np.linspace(segment[0], segment[-1], len(segment))
    w = 1.0 - segment / d_open
    return normalise(w, amplitude)


def normalise(w: np.ndarray, amplitude: Amplitude) -> np.ndarray:
    """FC: scale so the maximum closure is 1; NC: unchanged (natural amplitude)."""
    if amplitude == "NC":
        return np.asarray(w, dtype=float).copy()
    if amplitude == "FC":
        peak = float(np.max(w))
        if peak <= 0:
            raise ValueError("amplitude: cannot normalise FC a profile that never closes")
        return np.asarray(w, dtype=float) / peak
    raise ValueError(f"amplitude: must be 'FC' or 'NC', got {amplitude!r}")


def downsample(high: np.ndarray, factor: int = 10, blur: bool = True) -> np.ndarray:
    """Bring a high-rate sequence (curve or image stack, time on axis 0) down by ``factor``.

    With ``blur`` each output frame ``k`` is the mean of input frames ``k·factor - factor/2 …
    k·factor + factor/2 - 1`` (edges repeat the first / last frame); without, it is input frame
    ``k·factor``. Output length is ``(len(high) - 1) // factor + 1``.
    """
    high = np.asarray(high)
    n_out = (len(high) - 1) // factor + 1
    centres = np.arange(n_out) * factor
    if not blur:
        return high[centres]
    offsets = np.arange(factor) - factor // 2
    idx = np.clip(centres[:, None] + offsets[None, :], 0, len(high) - 1)
    return high[idx].astype(float).mean(axis=1)


def _apex_30(n_frames: float, fraction: float) -> int:
    """The closed frame of an ``n_frames`` blink: whole, after at least one frame of closing,
    before at least one of opening (see the module's Notes for fractional ``n_frames``)."""
    return int(min(max(round((n_frames - 1) * fraction), 1), math.floor(n_frames - 2)))


def _intervals(duration_frames: float, factor: int) -> int:
    """Intervals at ``30 × factor`` fps of an N-frame blink; ValueError if not whole."""
    scaled = factor * (duration_frames - 1)
    if abs(scaled - round(scaled)) > 1e-6:
        raise ValueError(
            f"duration_frames: must be a multiple of 1/{factor} frame (the blink is drawn at "
            f"{factor} x the clip's rate), got {duration_frames}"
        )
    return int(round(scaled))


POOL_SIZE = 100
"""Model blinks generated to select the model exemplars from (Ch2 §2.3.1)."""


@dataclass(frozen=True)
class Exemplars:
    """Which recorded blink and which model profile each exemplar number uses (see Notes)."""

    real: tuple[int, ...]
    model: tuple[tuple[np.ndarray, float, float], ...]
    pool_valid: int


# Keyed by object identity; each entry keeps its model and recordings alive, so an id is never
# reused for another object while its entry exists.
_EXEMPLARS: dict[tuple[int, int, int], tuple[object, object, Exemplars]] = {}


def exemplars(model: PCAProfileModel, real: list[np.ndarray], seed: int = 0) -> Exemplars:
    """The random selection of recorded blinks and the matched model blinks (cached).

    Parameters
    ----------
    model : PCAProfileModel
        Blink model at 300 fps (NC closure).
    real : list of numpy.ndarray
        Recorded blinks (NC closure at 300 fps).
    seed : int
        The stored seed of both draws.

    Returns
    -------
    Exemplars
        ``real[k - 1]`` indexes ``real`` for exemplar k; ``model[k - 1]`` is its matched
        ``(normalised profile, closing, opening)``; ``pool_valid`` counts the valid profiles of
        the 100 generated.
    """
    first = real[0] if real else None
    key = (id(model), id(first), int(seed))
    if key in _EXEMPLARS:
        return _EXEMPLARS[key][2]
    rng = np.random.default_rng([int(seed), 2011])
    order = tuple(int(i) for i in rng.permutation(len(real)))
    pool = [model.generate(rng.uniform(-model.sd, model.sd)) for _ in range(POOL_SIZE)]
    pool = [p for p in pool if model.is_valid(*p)]
    feats = np.array([[c + o, float(np.max(b))] for b, c, o in pool]).reshape(-1, 2)
    wanted = np.array([[len(real[i]) - 1, float(np.max(real[i]))] for i in order]).reshape(-1, 2)
    scale = wanted.std(axis=0, ddof=1) if len(wanted) > 1 else np.ones(2)
    scale = np.where(scale > 0, scale, 1.0)
    free = list(range(len(pool)))
    chosen = []
    for target in wanted[: len(pool)]:
        dist = np.hypot(*((feats[free] - target) / scale).T)
        chosen.append(pool[free.pop(int(np.argmin(dist)))])
    out = Exemplars(order, tuple(chosen), len(pool))
    _EXEMPLARS[key] = (model, first, out)
    return out


def blink_curve(
    profile: str,
    *,
    duration_frames: float | None = None,
    amplitude: Amplitude = "FC",
    exemplar: int = 1,
    seed: int = 0,
    model: PCAProfileModel,
    real: list[np.ndarray],
    factor: int = 10,
) -> np.ndarray:
    """Closure curve of one blink at ``30 × factor`` fps (the rate it is rendered at).

    Parameters
    ----------
    profile : str
        One of :data:`PROFILES` (case-insensitive).
    duration_frames : float, optional
        Blink length in 30 fps frames (N, start and end keys inclusive), a multiple of
        ``1 / factor`` such as 7.5 (see Notes); by default the model exemplar's duration
        ("model" and the textbook curves) or the recording's ("real").
    amplitude : {"FC", "NC"}
        Fully or naturally closed.
    exemplar : int
        Which exemplar (1-based, see :func:`exemplars`): the k-th randomly drawn recorded blink,
        the model blink matched to it, and for AL/AL-ease that model blink's closing fraction.
    seed : int
        The stored seed of the exemplar selection.
    model : PCAProfileModel
        Blink model fitted on NC closure at 300 fps.
    real : list of numpy.ndarray
        Recorded blinks as NC closure at 300 fps.
    factor : int
        Render-rate multiple of 30 fps (10 → 300 fps).

    Returns
    -------
    numpy.ndarray
        Closure at 300 fps, starting and ending at the blink's open keys.
    """
    kind = {p.lower(): p for p in PROFILES}.get(str(profile).lower())
    if kind is None:
        raise ValueError(f"profile: unknown {profile!r}; choose one of {list(PROFILES)}")
    if duration_frames is not None:
        if not 3 <= duration_frames <= 60:
            raise ValueError(f"duration_frames: must be in 3..60, got {duration_frames}")
        _intervals(duration_frames, factor)
    if not real:
        raise ValueError("exemplar: no recorded blinks to select exemplars from")
    chosen = exemplars(model, real, seed)
    count = len(chosen.model) if kind != "real" else len(chosen.real)
    if not 1 <= int(exemplar) <= count:
        raise ValueError(f"exemplar: must be in 1..{count} ({kind} exemplars), got {exemplar}")
    if kind == "real":
        w = real[chosen.real[int(exemplar) - 1]]
        if duration_frames is not None:
            n_hi = _intervals(duration_frames, factor)
            a = int(np.argmax(w))
            frac = a / (len(w) - 1)
            n_c = factor * _apex_30(duration_frames, frac)
            w = retime(w, a, n_c, n_hi - n_c)
        return normalise(w, amplitude)
    body, c, o = chosen.model[int(exemplar) - 1]
    if duration_frames is None:
        duration_frames = max(int(round((c + o) * 30.0 / model.fps)) + 1, 4)
    n = duration_frames
    apex30 = (n - 1) / 2 if kind in ("SL", "SL-ease") else _apex_30(n, c / (c + o))
    n_hi = _intervals(n, factor) + 1
    apex_hi = factor * apex30
    if kind == "model":
        w = retime(body, model.closing_len, int(apex_hi), n_hi - 1 - int(apex_hi))
    else:
        make = linear_profile if kind in ("SL", "AL") else ease_profile
        w = make(n_hi, apex=apex_hi) * float(np.max(body))  # NC keeps the model's amplitude
    # The blink starts and ends exactly at its open keys; a generated profile may dip a little
    # below 0 (eye wider than at rest) which the two-blendshape rig cannot show, so clip it.
    w = np.clip(w, 0.0, None)
    w[0] = w[-1] = 0.0
    return normalise(w, amplitude)


def lower_lid(closure_curve: np.ndarray, motion: str) -> tuple[np.ndarray, np.ndarray]:
    """Lower-lid displacement (vertical, horizontal) for a closure curve (Ch2 Exp3).

    The lower lid rises and moves towards the nose as the eye closes (Figure 2.2); here both
    displacements are proportional to the closure, in units of the renderer (fractions of the eye
    opening and of the eye width). ``motion`` is one of ``both``, ``vertical``, ``horizontal``,
    ``none``.
    """
    gains = {
        "both": (1.0, 1.0),
        "vertical": (1.0, 0.0),
        "horizontal": (0.0, 1.0),
        "none": (0.0, 0.0),
    }
    if motion not in gains:
        raise ValueError(f"lower_lid: unknown {motion!r}; choose one of {sorted(gains)}")
    gv, gh = gains[motion]
    w = np.clip(np.asarray(closure_curve, dtype=float), 0.0, None)
    return gv * w, gh * w
