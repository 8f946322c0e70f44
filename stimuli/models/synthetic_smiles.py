"""SYNTHETIC smile recordings calibrated to the thesis's Table 3.3 (the recordings are not public).

Seven vertices per actor (:data:`~perceptlab.stimuli.schematic.face.SMILE_VERTICES`), in mm with
head
motion removed (Ch3 §3.2.2), at 120 fps. Actor SD has 25 spontaneous smiles (the model's training
set, Ch4 §4.2) and 3 posed ones; actor KB 3 of each (Ch3 §3.2.3). The twelve smiles of Ch3's
experiments (``KB_p1`` … ``SD_s3``) take their row of Table 3.3: duration, spatial nonlinearity
and both mouth-corner speeds are met to within 1 % (``tests/stimuli/models/test_synthetic.py``);
the 22
other SD smiles draw each measure uniformly from the range of SD's spontaneous rows widened by
a third, with durations of 3–6.5 s.

Notes
-----
A smile is ``V(t) = V(1) + r(t) P + 4 r(t)(1 − r(t)) Q + noise``: ``r`` is its interpolation
function (0 at both ends, 1 at the peak), ``P`` the peak displacement and ``Q`` a displacement off
the straight path, orthogonal to ``P`` over all coordinates (so the least-squares weight of
eq. 3.3 recovers ``r`` and ``Q`` is what SL removes). ``Q`` points mostly in depth (mouth corners
and cheeks moving forward as they rise), which a frontal view would hide. The noise is smooth
(cleaned motion capture, Ch3 §3.2.2), SD 0.01 mm. ``P`` and ``Q`` are scaled by fixed-point
iteration until the two mouth-corner speeds (mean ``|ΔV| × fps``, Table 3.3) and the spatial
nonlinearity (mean distance to SL-TN) hit their targets.

Posed smiles rise and fall smoothly with one peak. Spontaneous smiles are laughter-like (Ch3 §3.6,
Ch4 §4.1): after the rise, two to four pulses in which the amplitude falls and rises again, each
pulse of its own depth and width, and sometimes a small dip below neutral as the lips are pressed
together at the release (Ch3 §3.3.2, "rc may leave [0, 1]"). With 25 such smiles the PCA model
needs ten components for 98 % of the variance, as in Ch4 §4.2.1.

References
----------
Thesis Ch3 Table 3.3, §3.2.2, §3.3.2, §3.5, §3.6; Ch4 §4.1, §4.2.1.

Examples
--------
>>> smiles = synthetic_smiles()
>>> len(smiles), sum(1 for s in smiles if s[0].startswith("SD_s"))
(34, 25)
"""

from __future__ import annotations

import numpy as np
from perceptlab.stimuli.models.smiles import mouth_corner_speeds, spatial_nonlinearity
from perceptlab.stimuli.schematic.face import SMILE_VERTICES as VERTICES
from scipy.ndimage import gaussian_filter1d

FPS = 120

TABLE_3_3: dict[str, tuple[float, float, float, float]] = {
    # smile: (duration s, spatial nonlinearity mm, right and left mouth-corner speed mm/s)
    "KB_p1": (3.68, 0.62, 6.89, 7.99),
    "KB_p2": (3.45, 0.60, 7.38, 9.33),
    "KB_p3": (3.96, 0.62, 6.98, 8.13),
    "KB_s1": (4.71, 0.85, 4.61, 6.72),
    "KB_s2": (4.09, 0.65, 3.68, 5.26),
    "KB_s3": (5.70, 0.64, 2.44, 3.83),
    "SD_p1": (2.10, 0.46, 4.03, 3.73),
    "SD_p2": (1.70, 0.08, 0.78, 1.06),
    "SD_p3": (2.10, 0.44, 3.85, 5.23),
    "SD_s1": (5.00, 0.49, 3.89, 4.41),
    "SD_s2": (5.25, 0.58, 3.22, 4.50),
    "SD_s3": (5.17, 0.32, 3.13, 3.94),
}
"""Thesis Table 3.3, the twelve smiles of Ch3's experiments."""

NEUTRAL = {
    # mm; x to the viewer's right, y up (eye line at 0), z towards the camera.
    "SD": {
        "mouth_r": (-23.0, -44.0, 0.0),
        "mouth_l": (23.0, -44.0, 0.0),
        "lip_upper": (0.0, -41.0, 7.0),
        "lip_lower": (0.0, -47.5, 6.5),
        "cheek_r": (-36.0, -22.0, 4.0),
        "cheek_l": (36.0, -22.0, 4.0),
        "chin": (0.0, -79.0, 4.0),
    },
    "KB": {
        "mouth_r": (-26.0, -48.0, 0.0),
        "mouth_l": (26.0, -48.0, 0.0),
        "lip_upper": (0.0, -45.0, 7.5),
        "lip_lower": (0.0, -51.5, 7.0),
        "cheek_r": (-40.0, -25.0, 4.0),
        "cheek_l": (40.0, -25.0, 4.0),
        "chin": (0.0, -89.0, 5.0),
    },
}
"""Each actor's neutral face (the two faces differ, as the actors' did, Ch3 §3.2.1)."""

# Direction of the peak displacement per vertex (mouth corners out, up and back; the lower lip
# drops as the mouth opens; cheeks rise) and of the off-path displacement (mostly depth).
_PEAK = np.array(
    [
        (-0.55, 0.70, -0.45),
        (0.55, 0.70, -0.45),
        (0.0, 0.20, -0.15),
        (0.0, -0.45, -0.10),
        (-0.12, 0.55, 0.25),
        (0.12, 0.55, 0.25),
        (0.0, -0.30, 0.0),
    ]
)
_OFF = np.array(
    [
        (-0.05, -0.10, 0.35),
        (0.05, -0.10, 0.35),
        (0.0, 0.15, 0.90),
        (0.0, -0.30, 0.90),
        (-0.15, 0.15, 1.10),
        (0.15, 0.15, 1.10),
        (0.0, -0.20, 0.60),
    ]
)


def interpolation_function(
    rng: np.random.Generator, n: int, spontaneous: bool, pulses: int | None = None
) -> np.ndarray:
    """A smile's r(t) over ``n`` frames: 0 at both ends, maximum 1.

    Posed: a smooth rise, a short hold and a smooth fall. Spontaneous: the rise, then ``pulses``
    (default 2–4, random) dips and recoveries of random depth and width, then the fall.
    """
    t = np.linspace(0.0, 1.0, n)
    if spontaneous:
        rise, fall = rng.uniform(0.12, 0.28), rng.uniform(0.55, 0.8)
    else:
        rise, fall = rng.uniform(0.25, 0.4), rng.uniform(0.55, 0.7)
    up = 0.5 - 0.5 * np.cos(np.pi * np.clip(t / rise, 0, 1))
    down = 0.5 + 0.5 * np.cos(np.pi * np.clip((t - fall) / (1 - fall), 0, 1))
    r = up * down
    if spontaneous:
        k = int(rng.integers(2, 5)) if pulses is None else int(pulses)
        centres = np.sort(rng.uniform(rise + 0.03, fall + 0.15, k))
        for c in centres:
            width = rng.uniform(0.025, 0.065)
            r = r * (1.0 - rng.uniform(0.2, 0.45) * np.exp(-0.5 * ((t - c) / width) ** 2))
        if rng.random() < 0.4:  # lips pressed together at the release: rc dips below 0
            r = r - rng.uniform(0.03, 0.08) * np.exp(-0.5 * ((t - 0.93) / 0.03) ** 2)
    r[0] = r[-1] = 0.0
    return r / r.max()


def _orthogonal(q: np.ndarray, p: np.ndarray) -> np.ndarray:
    flat_p, flat_q = p.ravel(), q.ravel()
    return (flat_q - flat_p * (flat_q @ flat_p) / (flat_p @ flat_p)).reshape(q.shape)


def calibrated_smile(
    rng: np.random.Generator,
    actor: str,
    spontaneous: bool,
    duration_s: float,
    nonlinearity_mm: float,
    speed_right: float,
    speed_left: float,
) -> np.ndarray:
    """Vertices (frames × 7 × 3, mm) of one smile meeting the four Table 3.3 measures."""
    n = int(round(duration_s * FPS))
    r = interpolation_function(rng, n, spontaneous)
    v1 = np.array([NEUTRAL[actor][k] for k in VERTICES])
    shape_p = _PEAK * rng.uniform(0.85, 1.15, (len(VERTICES), 1))
    shape_q = _OFF * rng.uniform(0.7, 1.3, (len(VERTICES), 1))
    noise = gaussian_filter1d(rng.normal(0.0, 1.0, (n, len(VERTICES), 3)), 8.0, axis=0)
    noise *= 0.01 / noise.std()
    bend = (4 * r * (1 - r))[:, None, None]
    gain = np.array([4.0, 4.0, 1.0])  # right corner, left corner, everything else
    q_gain = 1.0
    for _ in range(300):
        p = shape_p * np.r_[gain[:2], [0.5 * (gain[0] + gain[1])] * 5][:, None]
        q = _orthogonal(shape_q, p) * q_gain
        # Measured as written to the CSV (3 decimals), so the file meets the targets.
        v = np.round(v1 + r[:, None, None] * p + bend * q + noise, 3)
        speeds = mouth_corner_speeds(v, FPS, 0, 1)
        nl = spatial_nonlinearity(v)
        ratios = np.array([speed_right / speeds["right"], speed_left / speeds["left"]])
        if np.all(np.abs(ratios - 1) < 1e-4) and abs(nonlinearity_mm / nl - 1) < 1e-4:
            break
        gain[:2] *= ratios
        q_gain *= nonlinearity_mm / nl
    return v


def synthetic_smiles(seed: int = 2) -> list[tuple[str, str, str, np.ndarray]]:
    """Every synthetic smile as ``(smile id, actor, smile_type, vertices)``, deterministic."""
    rng = np.random.default_rng(seed)
    out = []
    for sid, (dur, nl, right, left) in TABLE_3_3.items():
        actor, kind = sid[:2], "spontaneous" if sid[3] == "s" else "posed"
        v = calibrated_smile(rng, actor, kind == "spontaneous", dur, nl, right, left)
        out.append((sid, actor, kind, v))
    sd = [TABLE_3_3[f"SD_s{i}"] for i in (1, 2, 3)]
    lo, hi = np.min(sd, axis=0), np.max(sd, axis=0)
    lo, hi = lo - (hi - lo) / 3, hi + (hi - lo) / 3
    for i in range(4, 26):
        _, nl, right, left = rng.uniform(lo, hi)
        dur = rng.uniform(3.0, 6.5)
        v = calibrated_smile(rng, "SD", True, dur, nl, right, max(left, right))
        out.append((f"SD_s{i}", "SD", "spontaneous", v))
    order = {"SD": 0, "KB": 1}
    return sorted(out, key=lambda s: (order[s[1]], s[2] != "spontaneous", int(s[0][4:])))
