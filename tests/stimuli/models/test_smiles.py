"""Smile conditions (Ch3 §3.3.2), blend weight rc (eq. 3.3/4.1), Table 3.3 measures, head motion."""

from __future__ import annotations

import numpy as np
import pytest
from perceptlab.stimuli.models.profiles import linear_profile
from perceptlab.stimuli.models.recordings import smile_data
from perceptlab.stimuli.models.smiles import (
    blend_weight,
    condition,
    head_motion,
    mouth_corner_speeds,
    peak_frame,
    sl_tl,
    sl_tn,
    sn_tl,
    spatial_nonlinearity,
    weight_onto,
)


def _curved_smile(seed: int = 0, n: int = 241, p: int = 90) -> tuple[np.ndarray, np.ndarray]:
    """A smile with a planted blend weight r(t) and curved (off-line) vertex paths."""
    rng = np.random.default_rng(seed)
    t = np.arange(n, dtype=float)
    r = np.where(t <= p, np.sin(np.pi / 2 * t / p) ** 2, np.cos(np.pi / 2 * (t - p) / (n - 1 - p)))
    r = r + 0.1 * np.sin(2 * np.pi * t / 60) * r * (1 - r)  # multiple peaks, not monotone
    v1 = rng.normal(0, 20, (6, 3))
    peak = rng.normal(0, 6, (6, 3))
    off = rng.normal(0, 2, (6, 3))
    V = v1 + r[:, None, None] * peak + (4 * r * (1 - r))[:, None, None] * off
    return V, r


def test_peak_frame_and_rc_recover_a_planted_blend_weight() -> None:
    rng = np.random.default_rng(1)
    v1, vp = rng.normal(0, 10, (8, 3)), rng.normal(0, 10, (8, 3))
    w = np.r_[np.linspace(0, 1, 40) ** 2, 1 - 1.1 * np.linspace(0, 1, 60)[1:] ** 0.7]
    w[-1] = 0.05
    V = v1 + w[:, None, None] * (vp - v1) + rng.normal(0, 0.01, (len(w), 8, 3))
    assert peak_frame(V) == 39
    rc = blend_weight(V)
    assert np.max(np.abs(rc - w)) < 0.01
    assert rc.min() < 0  # rc may leave [0, 1] (Ch3 §3.3.2): here the release overshoots


def test_sl_tl_equals_the_linear_two_blendshape_blend() -> None:
    V, _ = _curved_smile()
    V[-1] = V[0]  # the smile ends in the neutral pose it started from
    p = peak_frame(V)
    w = linear_profile(len(V), apex=p)
    blend = V[0] + w[:, None, None] * (V[p] - V[0])
    assert np.allclose(sl_tl(V), blend, atol=1e-9)
    assert np.allclose(condition(V, "SL-TL"), blend, atol=1e-9)


def test_sl_tn_is_on_the_line_with_the_data_timing() -> None:
    V, r = _curved_smile()
    p = peak_frame(V)
    out = sl_tn(V, p)
    # Every frame of the onset lies on the segment V(1) → V(p) with the least-squares weight.
    w = weight_onto(out[: p + 1], V[0], V[p])
    assert np.allclose(out[: p + 1], V[0] + w[:, None, None] * (V[p] - V[0]), atol=1e-9)
    assert np.allclose(w, weight_onto(V[: p + 1], V[0], V[p]), atol=1e-9)
    assert np.allclose(out[[0, p, -1]], V[[0, p, -1]])


def test_sn_tl_has_constant_speed_along_the_recorded_path() -> None:
    V, _ = _curved_smile()
    p = peak_frame(V)
    out = sn_tl(V, p)
    assert np.allclose(out[[0, p, -1]], V[[0, p, -1]])
    for lo, hi in ((0, p), (p, len(V) - 1)):
        steps = np.linalg.norm(np.diff(out[lo : hi + 1], axis=0), axis=2)  # frames × vertices
        path = np.linalg.norm(np.diff(V[lo : hi + 1], axis=0), axis=2).sum(axis=0)
        # Speed = PathLength / (p − 1) along the path. Steps are measured as chords, which cut
        # the recorded polyline's corners, so allow 2 % per step and 0.1 % overall.
        assert np.allclose(steps, path / (hi - lo), rtol=2e-2)
        assert np.allclose(steps.sum(axis=0), path, rtol=1e-3)
    # The recording itself does not move at constant speed.
    raw = np.linalg.norm(np.diff(V[: p + 1], axis=0), axis=2)
    assert raw.std(axis=0).min() > 0.1 * raw.mean(axis=0).min()


def test_spatial_nonlinearity_is_zero_for_a_linear_smile_and_positive_for_a_curved_one() -> None:
    V, _ = _curved_smile()
    assert spatial_nonlinearity(V) > 0.1
    assert spatial_nonlinearity(sl_tn(V)) == pytest.approx(0.0, abs=1e-9)


def test_mouth_corner_speeds_and_table_3_3_on_the_synthetic_smiles() -> None:
    smiles = smile_data()
    sp = [s for s in smiles if s.smile_type == "spontaneous"]
    po = [s for s in smiles if s.smile_type == "posed"]
    assert len(sp) >= 20 and len(po) >= 6
    # As in Table 3.3, spontaneous smiles last longer and are more nonlinear on average.
    assert np.mean([len(s.vertices) for s in sp]) > np.mean([len(s.vertices) for s in po])
    nl = lambda group: np.mean([spatial_nonlinearity(s.vertices) for s in group])  # noqa: E731
    assert nl(sp) > nl(po)
    s = sp[0]
    names = list(s.vertex_names)
    speeds = mouth_corner_speeds(s.vertices, s.fps, names.index("mouth_r"), names.index("mouth_l"))
    step = np.linalg.norm(np.diff(s.vertices[:, names.index("mouth_l")], axis=0), axis=1)
    assert speeds["left"] == pytest.approx(step.mean() * s.fps)
    assert speeds["difference"] == pytest.approx(speeds["left"] - speeds["right"])


def test_head_motion_amplitudes_noise_and_seed() -> None:
    profile = np.r_[np.linspace(0, 1, 500), np.linspace(1, 0, 500)]
    lower, upper = head_motion(profile, 3)
    again = head_motion(profile, 3)
    assert np.array_equal(lower, again[0]) and np.array_equal(upper, again[1])
    # Proportional to the profile (12° and 3°), noise RMS = signal RMS / 5.
    for got, amp in ((lower, 12.0), (upper, 3.0)):
        slope = np.polyfit(profile, got, 1)[0]
        assert slope == pytest.approx(amp, rel=0.1)
        noise = got - amp * profile
        rms = np.sqrt(np.mean((amp * profile) ** 2))
        assert noise.std() == pytest.approx(rms / 5, rel=0.1)
    assert not np.allclose(lower / 12, upper / 3)  # independent noise on the two joints
    with pytest.raises(ValueError, match="snr"):
        head_motion(profile, 0, snr=0)


def test_bad_input_names_the_field() -> None:
    with pytest.raises(ValueError, match="vertices"):
        peak_frame(np.zeros((5, 3)))
    with pytest.raises(ValueError, match="condition"):
        condition(_curved_smile()[0], "SX-TX")
