"""Smiles from vertex trajectories: peak, blend weight rc(t), the four space/time conditions,
spatial nonlinearity, mouth-corner speeds, the generative smile model and plausible head motion.

Vertex trajectories ``V`` have shape ``(frames, vertices, 3)``; frame index 0 is the thesis's
frame 1 (neutral start), ``p`` the peak frame and ``n - 1`` the last frame.

Notes
-----
Peak (Ch4 §4.2.1): ``p = argmax_t Σ_i ||V_i(t) − V_i(1)||``.

Blend weight (eq. 3.3 / 4.1, whose "+" is read as the residual's "−"): the least-squares
``rc(t) = <V(t) − V(1), V(p) − V(1)> / ||V(p) − V(1)||²`` over all vertex coordinates, so
``rc(1) = 0`` and ``rc(p) = 1``; it may leave [0, 1] (Ch3 §3.3.2).

Conditions, per phase (onset ``1 … p`` from base ``V(1)``, offset ``p … n`` towards ``V(n)``):

- SL-TL (eq. 3.1): ``V(1) + (t − 1)/(p − 1) [V(p) − V(1)]`` — two blendshapes, linear weight;
- SL-TN (eq. 3.2): ``V(1) + rc(t) [V(p) − V(1)]`` with the phase's least-squares weight;
- SN-TL (eq. 3.4): each vertex moves along its recorded path at constant speed,
  ``|V_i(t+1) − V_i(t)|_path = PathLength_i / (p − 1)`` (arc length, so positions stay on the
  recorded polyline);
- SN-TN: the recording itself.

Spatial nonlinearity (Table 3.3, after Cosker et al.): the mean over frames and vertices of
``||V_i(t) − V_i^{SL-TN}(t)||`` in mm (the per-frame sum divided by the duration in frames).
Mouth-corner speed (Table 3.3): mean of ``|V(t+1) − V(t)| × fps`` over the smile, mm/s.

Head motion (Ch4 §4.2.2): lower-neck pitch ``12° × profile + noise`` and upper-neck pitch
``3° × profile + noise``; the noise is white, Gaussian, with RMS equal to the scaled profile's RMS
divided by the signal-to-noise ratio 5 (the thesis does not say whether its SNR is in amplitude or
power; amplitude keeps the jitter within about 1.5°).

References
----------
Trutoiu, L. C., Carter, E. J., Pollard, N., Cohn, J. F., Hodgins, J. K. (2014). Spatial and
temporal linearities in posed and spontaneous smiles. ACM TAP 11(3). Thesis Ch3 §3.3.2, §3.5,
Ch4 §4.2.

Examples
--------
>>> import numpy as np
>>> t = np.linspace(0, 1, 11)[:, None, None]
>>> V = np.concatenate([t, 1 - t[1:]]) * np.ones((1, 2, 3))
>>> peak_frame(V), float(blend_weight(V)[10])
(10, 1.0)
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from perceptlab.stimuli.models.pca_profile import PCAProfileModel
from perceptlab.stimuli.models.profiles import ease_profile

CONDITIONS = ("SN-TN", "SL-TN", "SN-TL", "SL-TL")


def _check(V: np.ndarray) -> np.ndarray:
    V = np.asarray(V, dtype=float)
    if V.ndim != 3 or V.shape[2] != 3 or V.shape[0] < 3:
        raise ValueError(f"vertices: expected (frames >= 3, vertices, 3), got {V.shape}")
    return V


def peak_frame(V: np.ndarray) -> int:
    """Frame of maximum summed per-vertex displacement from frame 0."""
    V = _check(V)
    return int(np.argmax(np.linalg.norm(V - V[0], axis=2).sum(axis=1)))


def _peak(V: np.ndarray, p: int | None) -> int:
    p = peak_frame(V) if p is None else int(p)
    if not 0 < p < len(V) - 1:
        raise ValueError(f"peak: must be strictly inside the smile, got {p} of {len(V)}")
    return p


def weight_onto(V: np.ndarray, base: np.ndarray, target: np.ndarray) -> np.ndarray:
    """Least-squares weight w(t) minimising ``||V(t) − base − w(t)(target − base)||``."""
    axis = (target - base).ravel()
    denom = float(axis @ axis)
    if denom == 0:
        raise ValueError("vertices: the peak equals the base frame; no smile to fit")
    return (V - base).reshape(len(V), -1) @ axis / denom


def blend_weight(V: np.ndarray, p: int | None = None) -> np.ndarray:
    """rc(t) of eq. 4.1: the weight of blendshape V(p) over V(1) for the whole smile."""
    V = _check(V)
    p = _peak(V, p)
    return weight_onto(V, V[0], V[p])


def _phases(V: np.ndarray, p: int) -> tuple[tuple[np.ndarray, np.ndarray, np.ndarray], ...]:
    """(segment, base, peak) per phase, each segment starting at its base frame."""
    return ((V[: p + 1], V[0], V[p]), (V[p:][::-1], V[-1], V[p]))


def _join(first: np.ndarray, second_reversed: np.ndarray) -> np.ndarray:
    return np.concatenate([first, second_reversed[::-1][1:]])


def sl_tl(V: np.ndarray, p: int | None = None) -> np.ndarray:
    """Space linear, time linear (eq. 3.1), both phases."""
    V = _check(V)
    p = _peak(V, p)
    out = []
    for seg, base, peak in _phases(V, p):
        u = np.linspace(0.0, 1.0, len(seg))[:, None, None]
        out.append(base + u * (peak - base))
    return _join(*out)


def sl_tn(V: np.ndarray, p: int | None = None) -> np.ndarray:
    """Space linear, time nonlinear (eq. 3.2): each phase's least-squares weight on its line."""
    V = _check(V)
    p = _peak(V, p)
    out = []
    for seg, base, peak in _phases(V, p):
        w = weight_onto(seg, base, peak)[:, None, None]
        out.append(base + w * (peak - base))
    return _join(*out)


def _constant_speed(path: np.ndarray) -> np.ndarray:
    """Resample one vertex's polyline (frames × 3) to equal arc-length steps."""
    steps = np.linalg.norm(np.diff(path, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(steps)])
    if s[-1] == 0:
        return path.copy()
    target = np.linspace(0.0, s[-1], len(path))
    return np.stack([np.interp(target, s, path[:, k]) for k in range(3)], axis=1)


def sn_tl(V: np.ndarray, p: int | None = None) -> np.ndarray:
    """Space nonlinear, time linear (eq. 3.4): constant speed along each recorded path."""
    V = _check(V)
    p = _peak(V, p)
    out = []
    for seg, _, _ in _phases(V, p):
        out.append(np.stack([_constant_speed(seg[:, i]) for i in range(seg.shape[1])], axis=1))
    return _join(*out)


def condition(V: np.ndarray, name: str, p: int | None = None) -> np.ndarray:
    """Vertices of one of :data:`CONDITIONS` (``"SN-TN"`` returns a copy of the data)."""
    makers = {
        "SN-TN": lambda v, q: _check(v).copy(),
        "SL-TN": sl_tn,
        "SN-TL": sn_tl,
        "SL-TL": sl_tl,
    }
    if name not in makers:
        raise ValueError(f"condition: unknown {name!r}; choose one of {list(CONDITIONS)}")
    return makers[name](V, p)


def spatial_nonlinearity(V: np.ndarray, p: int | None = None) -> float:
    """Mean per-vertex distance (mm) between the recording and its SL-TN counterpart."""
    V = _check(V)
    return float(np.linalg.norm(V - sl_tn(V, p), axis=2).mean())


def mouth_corner_speeds(V: np.ndarray, fps: float, right: int, left: int) -> dict[str, float]:
    """Mouth-corner speeds of Table 3.3 (mm/s): right, left, average and left − right."""
    V = _check(V)
    speed = np.linalg.norm(np.diff(V, axis=0), axis=2).mean(axis=0) * fps
    r, lft = float(speed[right]), float(speed[left])
    return {"right": r, "left": lft, "average": 0.5 * (r + lft), "difference": lft - r}


def head_motion(
    profile: np.ndarray,
    rng: np.random.Generator | int,
    *,
    lower_deg: float = 12.0,
    upper_deg: float = 3.0,
    snr: float = 5.0,
) -> tuple[np.ndarray, np.ndarray]:
    """Plausible lower- and upper-neck pitch (degrees, backward positive) for a smile profile."""
    if snr <= 0:
        raise ValueError(f"snr: must be positive, got {snr}")
    rng = np.random.default_rng(rng)
    profile = np.asarray(profile, dtype=float)
    out = []
    for amplitude in (lower_deg, upper_deg):
        signal = amplitude * profile
        rms = float(np.sqrt(np.mean(signal**2)))
        out.append(signal + rng.normal(0.0, rms / snr, len(signal)))
    return out[0], out[1]


def fit_smile_model(
    weights: list[np.ndarray], fps: float, variance: float = 0.98
) -> PCAProfileModel:
    """PCA model of smile weights rc(t) (Ch4 §4.2.1: split at the peak, 98 % variance)."""
    return PCAProfileModel.fit(
        weights, fps=fps, variance=variance, valid=(-0.3, 1.3), tolerance=0.05, extreme="max"
    )


def smile_weight(
    model: PCAProfileModel, kind: Literal["model", "ease"], sample: int, fps: float, seed: int = 0
) -> tuple[np.ndarray, int]:
    """A generated smile weight at ``fps`` and its peak frame; ``ease`` has the same timing.

    The ease counterpart (Ch4 §4.3.2) is two flat-tangent Béziers with the model sample's
    durations from neutral to peak and from peak to the end.
    """
    body, c, o = model.sample(np.random.default_rng([int(seed), int(sample), 4]))
    w, apex = model.profile(body, c, o, fps)
    if kind == "ease":
        return ease_profile(len(w), apex=apex), apex
    if kind != "model":
        raise ValueError(f"smile_type: expected 'model' or 'ease', got {kind!r}")
    return w, apex
