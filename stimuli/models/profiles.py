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

The data-driven model is :class:`~perceptlab.stimuli.models.pca_profile.PCAProfileModel`.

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
