"""Interpolation profiles: linear, ease-in/ease-out Béziers and the PCA model (thesis Ch2, Ch4)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from perceptlab.stimuli.models.pca_profile import PCAProfileModel
from perceptlab.stimuli.models.profiles import (
    bezier_phase,
    ease_profile,
    linear_profile,
    retime,
)
from perceptlab.stimuli.models.recordings import blink_data


def test_linear_profiles_symmetric_and_asymmetric() -> None:
    assert linear_profile(9).tolist() == [0, 0.25, 0.5, 0.75, 1, 0.75, 0.5, 0.25, 0]
    al = linear_profile(9, apex=2)
    assert int(np.argmax(al)) == 2 and al[2] == 1.0
    assert np.allclose(np.diff(al[:3]), 0.5) and np.allclose(np.diff(al[2:]), -1 / 6)
    with pytest.raises(ValueError, match="apex"):
        linear_profile(9, apex=8)
    with pytest.raises(ValueError, match="n_frames"):
        linear_profile(2)


@pytest.mark.slow
@settings(max_examples=40, deadline=None)
@given(n=st.integers(5, 200), frac=st.floats(0.1, 0.9))
def test_ease_passes_through_keys_with_zero_slope_at_both_ends_of_each_phase(
    n: int, frac: float
) -> None:
    apex = int(round((n - 1) * frac))
    apex = min(max(apex, 1), n - 2)
    e = ease_profile(n, apex=apex)
    assert e[0] == pytest.approx(0, abs=1e-12) and e[-1] == pytest.approx(0, abs=1e-12)
    assert e[apex] == pytest.approx(1, abs=1e-9)
    assert np.all(e >= -1e-12) and np.all(e <= 1 + 1e-12)
    # Slope at the keys from a fine evaluation of each phase (finite difference).
    h = 1e-4
    for t0, t1, v0, v1 in ((0.0, apex, 0.0, 1.0), (apex, n - 1.0, 1.0, 0.0)):
        d = t1 - t0
        for t in (t0, t1):
            s = (t - t0) / d
            a = bezier_phase(np.array([t0 + d * min(s + h, 1)]), t0, t1, v0, v1)[0]
            b = bezier_phase(np.array([t0 + d * max(s - h, 0)]), t0, t1, v0, v1)[0]
            assert abs(a - b) / (h * d) < 1e-2
    # ...while the middle of each phase moves faster than a linear profile would.
    mid = apex // 2
    if apex >= 4:
        assert e[mid + 1] - e[mid] > 1.0 / apex


def test_ease_handle_half_matches_closed_form() -> None:
    # Maya's flat tangents at length 0.5: x(s) = 1.5 s − 1.5 s² + s³, y(s) = 3 s² − 2 s³.
    s = np.linspace(0, 1, 101)
    x = 1.5 * s - 1.5 * s**2 + s**3
    y = 3 * s**2 - 2 * s**3
    assert np.allclose(bezier_phase(x * 10, 0, 10, 0, 1), y, atol=1e-9)


def _series(seed: int, n: int = 15) -> list[np.ndarray]:
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        c, o = int(rng.integers(15, 30)), int(rng.integers(40, 70))
        a, k = rng.uniform(0.8, 1.0), rng.uniform(2.0, 5.0)
        u1, u2 = np.linspace(0, 1, c + 1), np.linspace(0, 1, o + 1)[1:]
        out.append(a * np.concatenate([u1 ** rng.uniform(1, 1.6), np.exp(-k * u2) * (1 - u2)]))
    return out


def test_pca_with_all_components_reproduces_training_series() -> None:
    series = _series(0)
    model = PCAProfileModel.fit(series, fps=300, n_components=len(series))
    for s in series:
        body, c, o = model.generate(model.project(s))
        # Durations come back exactly (scale columns), the series up to resampling error.
        assert c == pytest.approx(int(np.argmax(s)), abs=1e-9)
        assert o == pytest.approx(len(s) - 1 - int(np.argmax(s)), abs=1e-9)
        back = retime(body, model.closing_len, c, o)
        assert len(back) == len(s)
        assert np.max(np.abs(back - s)) < 0.02
        # The normalised row itself is reproduced to float precision.
        assert np.allclose(model._row(s), model.mean + model.project(s) @ model.components)


def test_pca_keeps_98_percent_and_samples_valid_seeded_profiles(tmp_path: Path) -> None:
    model = PCAProfileModel.fit(_series(1, 30), fps=300)
    kept = model.explained[: model.n_components].sum()
    assert kept >= 0.98 and model.explained[: model.n_components - 1].sum() < 0.98
    a, b = model.sample(7), model.sample(7)
    assert np.array_equal(a[0], b[0]) and a[1:] == b[1:]
    assert not np.array_equal(a[0], model.sample(8)[0])
    rng = np.random.default_rng(3)
    for _ in range(50):
        body, c, o = model.sample(rng)
        assert model.is_valid(body, c, o)
    path = model.save(tmp_path / "model.json")
    assert json.loads(path.read_text())["kind"] == "PCAProfileModel"
    again = PCAProfileModel.load(path)
    assert np.array_equal(again.sample(11)[0], model.sample(11)[0])


def test_invalid_profiles_are_rejected() -> None:
    model = PCAProfileModel.fit(_series(2), fps=300, valid=(0.0, 1.0), tolerance=0.0)
    # A coefficient far outside ±1 SD makes values leave [0, 1]: generate() gives it,
    # is_valid() rejects it, and sample() never returns such a profile.
    body, c, o = model.generate(np.r_[40 * model.sd[0], np.zeros(model.n_components - 1)])
    assert not model.is_valid(body, c, o)
    tight = PCAProfileModel.fit(_series(2), fps=300, valid=(0.5, 0.6), tolerance=0.0)
    with pytest.raises(RuntimeError, match="no valid profile"):
        tight.sample(0, max_tries=20)


def test_blink_model_closes_faster_than_it_opens() -> None:
    model, real = blink_data()
    assert model.closing_len < model.opening_len
    rng = np.random.default_rng(0)
    for _ in range(20):
        _, closing, opening = model.sample(rng)
        assert closing < opening
    # The thesis kept five components at 98 % on its blinks; on the synthetic set too.
    assert 2 <= model.n_components <= 8
    assert len(real) >= 40
