"""Interpolation functions (animation curves) for blinks and smiles, in frames at a given fps.

A profile is a 1-D array with one value per frame: 0 at rest (eye open, neutral face) and 1 at the
extreme (eye closed, smile peak). It has two phases split at the extreme (the *apex*): closing /
onset from frame 0 to the apex, opening / offset from the apex to the last frame.

A profile "of N frames" spans N frames from its start key to its end key inclusive, i.e. N - 1
frame intervals. At 300 fps an N-frame blink at 30 fps is ``10 * (N - 1) + 1`` frames long, which
matches the thesis's Figure 2.8 (61 and 101 frames at 300 fps are the 7- and 11-frame blinks).

Notes
-----
Linear profiles interpolate linearly from 0 to 1 at the apex and back (Ch2 §2.2.3, "Linear
profiles"): symmetric with the apex at the centre frame, asymmetric at a given frame.

Ease-in/ease-out profiles are two cubic Bézier curves, one per phase, with flat tangents and handles
half as long as the phase (Maya's flat tangents at length 0.5; Ch2 §2.2.3 and Ch4 §4.3.2). For a
phase from ``(t0, v0)`` to ``(t1, v1)`` with ``D = t1 - t0`` the control points are ``(t0, v0)``,
``(t0 + D/2, v0)``, ``(t1 - D/2, v1)``, ``(t1, v1)``, so

    x(s) = t0 + D (1.5 s - 1.5 s² + s³),     y(s) = v0 + (v1 - v0)(3 s² - 2 s³),   s ∈ [0, 1],

x is strictly increasing in s, and dy/dx = 0 at both ends of each phase.

The data-driven model (:class:`PCAProfileModel`) follows Ch2 §2.2.3 "Model profiles" and Ch4
§4.2.1: each training series is split at its extreme, each phase resampled (monotone cubic, PCHIP)
to the median phase length, the two phase scales (duration / median duration) appended as the last
two columns, PCA on the rows, the first k components kept (k is the smallest reaching 98 % of the
variance), new rows from coefficients drawn uniformly within ±1 SD of the training coefficients,
invalid rows (values outside the valid range, non-positive scales) rejected.

References
----------
Trutoiu, L. C. (2014). Perceptually Valid Dynamics for Smiles and Blinks. PhD thesis, Carnegie
Mellon University. Ch2 §2.2.3, Ch4 §4.2.1, §4.3.2.

Examples
--------
>>> linear_profile(5).tolist()
[0.0, 0.5, 1.0, 0.5, 0.0]
>>> ease_profile(9, apex=3)[[0, 3, 8]].tolist()
[0.0, 1.0, 0.0]
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np
from scipy.interpolate import PchipInterpolator


def _check_frames(n_frames: int, apex: float | None) -> float:
    if int(n_frames) != n_frames or n_frames < 3:
        raise ValueError(f"n_frames: must be an integer >= 3, got {n_frames}")
    apex = (n_frames - 1) / 2 if apex is None else float(apex)
    if not 0 < apex < n_frames - 1:
        raise ValueError(f"apex: must lie strictly inside (0, {n_frames - 1}), got {apex}")
    return apex


def linear_profile(n_frames: int, apex: float | None = None) -> np.ndarray:
    """Piecewise-linear profile 0 → 1 → 0 over ``n_frames`` frames.

    Parameters
    ----------
    n_frames : int
        Frames from start key to end key inclusive (>= 3).
    apex : float, optional
        Frame of the extreme; the centre ``(n_frames - 1) / 2`` (symmetric) by default.

    Returns
    -------
    numpy.ndarray
        Values at frames ``0 … n_frames - 1``.

    Examples
    --------
    >>> linear_profile(7, apex=2).round(2).tolist()
    [0.0, 0.5, 1.0, 0.75, 0.5, 0.25, 0.0]
    """
    apex = _check_frames(n_frames, apex)
    t = np.arange(n_frames, dtype=float)
    return np.interp(t, [0.0, apex, n_frames - 1.0], [0.0, 1.0, 0.0])


def bezier_phase(
    t: np.ndarray, t0: float, t1: float, v0: float, v1: float, handle: float = 0.5
) -> np.ndarray:
    """Evaluate one flat-tangent cubic Bézier phase at times ``t`` in ``[t0, t1]``.

    ``handle`` is the handle length as a fraction of the phase duration (0 < handle <= 0.5 keeps
    x(s) monotone). x(s) = t is solved by bisection, which is exact to float precision after 60
    halvings and needs no derivative.
    """
    if not 0 < handle <= 0.5:
        raise ValueError(f"handle: must be in (0, 0.5], got {handle}")
    duration = t1 - t0
    u = np.clip((np.asarray(t, dtype=float) - t0) / duration, 0.0, 1.0)
    lo, hi = np.zeros_like(u), np.ones_like(u)
    for _ in range(60):
        s = 0.5 * (lo + hi)
        x = 3 * handle * s * (1 - s) ** 2 + 3 * (1 - handle) * s**2 * (1 - s) + s**3
        below = x < u
        lo, hi = np.where(below, s, lo), np.where(below, hi, s)
    s = np.where(u <= 0.0, 0.0, np.where(u >= 1.0, 1.0, 0.5 * (lo + hi)))  # exact keys
    return v0 + (v1 - v0) * (3 * s**2 - 2 * s**3)


def ease_profile(n_frames: int, apex: float | None = None, handle: float = 0.5) -> np.ndarray:
    """Ease-in/ease-out profile: two flat-tangent cubic Béziers meeting at the apex.

    Parameters
    ----------
    n_frames : int
        Frames from start key to end key inclusive (>= 3).
    apex : float, optional
        Frame of the extreme (centre by default: the symmetric ease profile).
    handle : float
        Handle length as a fraction of each phase (0.5 = Maya's flat tangents as in the thesis).

    Returns
    -------
    numpy.ndarray
        Values at frames ``0 … n_frames - 1``; 0 at the ends, 1 at the apex (if it is a frame).
    """
    apex = _check_frames(n_frames, apex)
    t = np.arange(n_frames, dtype=float)
    up = bezier_phase(t, 0.0, apex, 0.0, 1.0, handle)
    down = bezier_phase(t, apex, n_frames - 1.0, 1.0, 0.0, handle)
    return np.where(t <= apex, up, down)


def retime(
    profile: np.ndarray,
    apex: int,
    closing: float,
    opening: float,
    n_closing: int | None = None,
    n_opening: int | None = None,
) -> np.ndarray:
    """Resample each phase of ``profile`` to a new number of frame intervals.

    Parameters
    ----------
    profile : numpy.ndarray
        Values per frame, extreme at index ``apex``.
    apex : int
        Index of the extreme.
    closing, opening : float
        New durations (frame intervals) of the two phases; the result has
        ``round(closing) + round(opening) + 1`` frames unless ``n_closing``/``n_opening`` given.
    n_closing, n_opening : int, optional
        Exact interval counts to sample (defaults: the rounded durations).

    Returns
    -------
    numpy.ndarray
        The re-timed profile; the apex value lands exactly on frame ``n_closing``.

    Notes
    -----
    Each phase is interpolated with a monotone cubic (PCHIP) on its normalised time axis, so
    resampling never overshoots the data (a plain cubic spline could create negative distances).
    """
    profile = np.asarray(profile, dtype=float)
    if not 0 < apex < len(profile) - 1:
        raise ValueError(f"apex: must be inside the profile, got {apex} of {len(profile)}")
    n_closing = int(round(closing)) if n_closing is None else n_closing
    n_opening = int(round(opening)) if n_opening is None else n_opening
    if n_closing < 1 or n_opening < 1:
        raise ValueError(f"closing/opening: need >= 1 interval each, got {closing}, {opening}")
    first = _resample(profile[: apex + 1], n_closing + 1)
    second = _resample(profile[apex:], n_opening + 1)
    return np.concatenate([first, second[1:]])


def _resample(values: np.ndarray, n: int) -> np.ndarray:
    if len(values) == n:
        return values.astype(float).copy()
    if len(values) < 3:
        return np.interp(np.linspace(0, 1, n), np.linspace(0, 1, len(values)), values)
    return PchipInterpolator(np.linspace(0, 1, len(values)), values)(np.linspace(0, 1, n))


@dataclass
class PCAProfileModel:
    """Data-driven profile model: PCA over phase-normalised profiles plus two phase scales.

    Attributes
    ----------
    fps : float
        Frame rate of the training series (durations are in its frames).
    closing_len, opening_len : int
        Median phase durations in frame intervals (the normalised phase lengths).
    mean : numpy.ndarray
        Mean row (``closing_len + opening_len + 1`` profile values, then two scales).
    components : numpy.ndarray
        Kept principal axes, shape ``(k, row_length)``.
    sd : numpy.ndarray
        Standard deviation of the training coefficients per kept component.
    explained : numpy.ndarray
        Variance fraction of every component (all of them, for reporting).
    valid : tuple of float
        Valid value range of generated profiles (with ``tolerance``).
    tolerance : float
        Slack allowed outside ``valid``.
    extreme : {"max", "min"}
        Whether the apex is the maximum (closure, smile weight) or the minimum (raw distance).
    """

    fps: float
    closing_len: int
    opening_len: int
    mean: np.ndarray
    components: np.ndarray
    sd: np.ndarray
    explained: np.ndarray
    valid: tuple[float, float] = (0.0, 1.0)
    tolerance: float = 0.05
    extreme: Literal["max", "min"] = "max"

    @property
    def n_components(self) -> int:
        """Number of kept components k."""
        return len(self.components)

    @classmethod
    def fit(
        cls,
        series: list[np.ndarray],
        fps: float,
        *,
        variance: float = 0.98,
        n_components: int | None = None,
        valid: tuple[float, float] = (0.0, 1.0),
        tolerance: float = 0.05,
        extreme: Literal["max", "min"] = "max",
    ) -> PCAProfileModel:
        """Fit the model on training series (one array per blink or smile).

        Parameters
        ----------
        series : list of numpy.ndarray
            Profiles sampled at ``fps``, each with its extreme strictly inside.
        fps : float
            Their frame rate.
        variance : float
            Keep the fewest components whose cumulative variance fraction reaches this.
        n_components : int, optional
            Keep exactly this many instead (``len(series)`` keeps all of them).
        valid, tolerance, extreme
            See the class attributes.

        Raises
        ------
        ValueError
            Naming ``series`` (fewer than 2, or an extreme at an end), ``variance`` or
            ``n_components``.
        """
        if len(series) < 2:
            raise ValueError(f"series: need at least 2 training series, got {len(series)}")
        if not 0 < variance <= 1:
            raise ValueError(f"variance: must be in (0, 1], got {variance}")
        apexes = [_apex(np.asarray(s, float), extreme) for s in series]
        for i, (s, a) in enumerate(zip(series, apexes, strict=True)):
            if not 0 < a < len(s) - 1:
                raise ValueError(f"series: item {i} has its {extreme} at an end (index {a})")
        closing = np.array([a for a in apexes], dtype=float)
        opening = np.array([len(s) - 1 - a for s, a in zip(series, apexes, strict=True)], float)
        c_len, o_len = int(np.median(closing)), int(np.median(opening))
        rows = np.array(
            [
                [*retime(np.asarray(s, float), a, c_len, o_len), c / c_len, o / o_len]
                for s, a, c, o in zip(series, apexes, closing, opening, strict=True)
            ]
        )
        mean = rows.mean(axis=0)
        _, sing, vt = np.linalg.svd(rows - mean, full_matrices=False)
        var = sing**2
        explained = var / var.sum() if var.sum() > 0 else np.ones_like(var) / len(var)
        if n_components is None:
            k = int(np.searchsorted(np.cumsum(explained), variance - 1e-12) + 1)
        elif 1 <= n_components <= len(sing):
            k = n_components
        else:
            raise ValueError(f"n_components: must be in 1..{len(sing)}, got {n_components}")
        scores = (rows - mean) @ vt[:k].T
        return cls(
            fps=float(fps),
            closing_len=c_len,
            opening_len=o_len,
            mean=mean,
            components=vt[:k],
            sd=scores.std(axis=0, ddof=1),
            explained=explained,
            valid=(float(valid[0]), float(valid[1])),
            tolerance=float(tolerance),
            extreme=extreme,
        )

    def project(self, profile: np.ndarray) -> np.ndarray:
        """Coefficients of a training-style series (normalised as in :meth:`fit`)."""
        row = self._row(np.asarray(profile, float))
        return (row - self.mean) @ self.components.T

    def _row(self, s: np.ndarray) -> np.ndarray:
        a = _apex(s, self.extreme)
        c, o = a, len(s) - 1 - a
        body = retime(s, a, self.closing_len, self.opening_len)
        return np.array([*body, c / self.closing_len, o / self.opening_len])

    def generate(self, coefficients: np.ndarray) -> tuple[np.ndarray, float, float]:
        """Profile from coefficients: ``(normalised profile, closing, opening)``.

        The normalised profile has ``closing_len + opening_len + 1`` frames with the apex at
        ``closing_len``; ``closing`` and ``opening`` are the generated phase durations in training
        frame intervals (scale × median). Re-time it with :func:`retime` or :meth:`profile`.
        """
        coefficients = np.asarray(coefficients, dtype=float)
        if coefficients.shape != (self.n_components,):
            raise ValueError(
                f"coefficients: expected shape ({self.n_components},), got {coefficients.shape}"
            )
        row = self.mean + coefficients @ self.components
        body = row[:-2]
        return body, row[-2] * self.closing_len, row[-1] * self.opening_len

    def is_valid(self, body: np.ndarray, closing: float, opening: float) -> bool:
        """True if values lie within ``valid`` ± ``tolerance`` and both durations are >= 1."""
        lo, hi = self.valid
        return bool(
            body.min() >= lo - self.tolerance
            and body.max() <= hi + self.tolerance
            and closing >= 1
            and opening >= 1
        )

    def sample(
        self, rng: np.random.Generator | int, *, max_tries: int = 1000
    ) -> tuple[np.ndarray, float, float]:
        """Draw one valid profile (coefficients uniform within ±1 SD; invalid ones rejected).

        Parameters
        ----------
        rng : numpy.random.Generator or int
            Random source or seed (same seed → same profile).
        max_tries : int
            Give up (``RuntimeError``) after this many rejections.

        Returns
        -------
        tuple
            ``(normalised profile, closing, opening)`` as in :meth:`generate`.
        """
        rng = np.random.default_rng(rng)
        for _ in range(max_tries):
            coefficients = rng.uniform(-self.sd, self.sd)
            body, closing, opening = self.generate(coefficients)
            if self.is_valid(body, closing, opening):
                return body, closing, opening
        raise RuntimeError(f"no valid profile in {max_tries} draws; check the training data")

    def profile(
        self,
        body: np.ndarray,
        closing: float,
        opening: float,
        fps: float,
        n_frames: int | None = None,
    ) -> tuple[np.ndarray, int]:
        """Re-time a generated profile to ``fps``; return ``(values, apex frame)``.

        With ``n_frames`` the total length is forced to exactly that many frames and the closing
        fraction ``closing / (closing + opening)`` is kept (rounded to a frame).
        """
        ratio = fps / self.fps
        if n_frames is None:
            n_c = max(int(round(closing * ratio)), 1)
            n_o = max(int(round(opening * ratio)), 1)
        else:
            if n_frames < 3:
                raise ValueError(f"n_frames: must be >= 3, got {n_frames}")
            total = n_frames - 1
            n_c = min(max(int(round(total * closing / (closing + opening))), 1), total - 1)
            n_o = total - n_c
        return retime(body, self.closing_len, n_c, n_o), n_c

    def to_json(self) -> dict:
        """The fitted model as a JSON-ready dict."""
        return {
            "kind": "PCAProfileModel",
            "fps": self.fps,
            "closing_len": self.closing_len,
            "opening_len": self.opening_len,
            "mean": self.mean.tolist(),
            "components": self.components.tolist(),
            "sd": self.sd.tolist(),
            "explained": self.explained.tolist(),
            "valid": list(self.valid),
            "tolerance": self.tolerance,
            "extreme": self.extreme,
        }

    def save(self, path: Path) -> Path:
        """Write :meth:`to_json` to ``path``."""
        Path(path).write_text(json.dumps(self.to_json(), indent=1))
        return Path(path)

    @classmethod
    def load(cls, path: Path) -> PCAProfileModel:
        """Read a model written by :meth:`save`."""
        data = json.loads(Path(path).read_text())
        if data.get("kind") != "PCAProfileModel":
            raise ValueError(f"kind: {path} is not a saved PCAProfileModel")
        return cls(
            fps=data["fps"],
            closing_len=data["closing_len"],
            opening_len=data["opening_len"],
            mean=np.array(data["mean"]),
            components=np.array(data["components"]).reshape(-1, len(data["mean"])),
            sd=np.array(data["sd"]),
            explained=np.array(data["explained"]),
            valid=tuple(data["valid"]),
            tolerance=data["tolerance"],
            extreme=data["extreme"],
        )


def _apex(series: np.ndarray, extreme: str) -> int:
    if extreme not in ("max", "min"):
        raise ValueError(f"extreme: must be 'max' or 'min', got {extreme!r}")
    return int(np.argmax(series) if extreme == "max" else np.argmin(series))
