"""Blink segmentation (Ch2 §2.2.3), FC/NC, 300 fps → 30 fps rendering, exact blink durations."""

from __future__ import annotations

import numpy as np
import pytest
from perceptlab.stimuli.models.blinks import (
    DURATIONS,
    PROFILES,
    Blink,
    blink_curve,
    closure,
    downsample,
    find_blinks,
    normalise,
)
from perceptlab.stimuli.models.recordings import blink_data
from perceptlab.stimuli.models.synthetic import EYELID_FPS, eyelid_signal


def _planted(seed: int) -> tuple[np.ndarray, list[Blink]]:
    """Blinks whose both phases meet the open level with a finite slope (well-defined ends)."""
    rng = np.random.default_rng(seed)
    n = 60 * EYELID_FPS
    w = np.zeros(n)
    planted = []
    start = 600
    while start + 800 < n:
        c, o = int(rng.integers(18, 32)), int(rng.integers(45, 90))
        u1, u2 = np.linspace(0, 1, c + 1), np.linspace(0, 1, o + 1)[1:]
        w[start : start + c + o + 1] = (
            rng.uniform(0.85, 1) * np.r_[np.sin(np.pi / 2 * u1), np.cos(np.pi / 2 * u2)]
        )
        planted.append(Blink(start, start + c, start + c + o))
        start += c + o + int(rng.integers(500, 1500))
    return 30 * (1 - w) + rng.normal(0, 0.1, n), planted


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_segmentation_finds_planted_blinks_within_two_frames_at_300_fps(seed: int) -> None:
    # Every key within ±2 frames of the 300 fps signal (a fifth of a frame at 30 fps). The
    # filtered signal alone puts starts 3–4 frames early and minima up to 5 late (the
    # forward-backward filter is a 19-tap triangle); the keys are placed on the raw signal.
    distance, planted = _planted(seed)
    found = find_blinks(distance)
    assert len(found) == len(planted) >= 10
    for p, f in zip(planted, found, strict=True):
        for got, want in ((f.start, p.start), (f.minimum, p.minimum), (f.end, p.end)):
            assert abs(got - want) <= 2, (p, f)


def test_the_filtered_signal_alone_would_miss_by_more_than_two_frames() -> None:
    # Why the keys are refined: the apex of the filtered signal is pulled towards the slower
    # opening. This guards the test above against planted blinks too easy to tell anything.
    from perceptlab.stimuli.models.blinks import smooth

    distance, planted = _planted(0)
    d = smooth(distance)
    late = [int(np.argmin(d[p.start : p.end])) + p.start - p.minimum for p in planted]
    assert max(late) > 2


def test_segmentation_on_asymptotic_openings() -> None:
    # The synthetic recordings open asymptotically: start and minimum are within 2 frames at
    # 300 fps; the end is where the lid stops moving (gradient < 0.1), in the opening's last half.
    distance, planted = eyelid_signal(np.random.default_rng(5), seconds=120)
    found = find_blinks(distance)
    assert len(found) == len(planted)
    for p, f in zip(planted, found, strict=True):
        assert abs(f.start - p.start) <= 2 and abs(f.minimum - p.minimum) <= 2
        assert p.minimum + 0.5 * p.opening <= f.end <= p.end + 2


def test_no_blinks_in_an_open_eye_and_threshold_matters() -> None:
    rng = np.random.default_rng(0)
    assert find_blinks(30 + rng.normal(0, 0.1, 6000)) == []
    distance, planted = _planted(3)
    # A threshold no gradient can meet finds no start or end, hence no blinks.
    assert find_blinks(distance, gradient_threshold=0.0) == []


def test_fc_and_nc_normalisation() -> None:
    distance, planted = _planted(4)
    b = find_blinks(distance)[0]
    nc, fc = closure(distance, b, "NC"), closure(distance, b, "FC")
    assert fc.max() == pytest.approx(1.0)
    assert 0.8 < nc.max() < 1.0 and np.allclose(fc, nc / nc.max())
    with pytest.raises(ValueError, match="amplitude"):
        normalise(nc, "XX")  # type: ignore[arg-type]


def test_downsample_blur_and_no_blur() -> None:
    hi = np.arange(101, dtype=float)
    assert downsample(hi, 10, blur=False).tolist() == list(range(0, 101, 10))
    blurred = downsample(hi, 10, blur=True)
    assert blurred[5] == pytest.approx(np.mean(np.arange(45, 55)))  # frames −5 … +4
    assert blurred[0] == pytest.approx(np.mean([0] * 5 + list(range(5))))


@pytest.mark.parametrize("profile", [p for p in PROFILES if p != "real"])
@pytest.mark.parametrize("n", DURATIONS)
def test_blink_lasts_exactly_its_duration(profile: str, n: int) -> None:
    model, real = blink_data()
    hi = blink_curve(profile, duration_frames=n, model=model, real=list(real), exemplar=2)
    assert len(hi) == 10 * (n - 1) + 1
    point = downsample(hi, 10, blur=False)
    assert len(point) == n and point[0] == 0 and point[-1] == 0
    assert np.all(point[1:-1] > 0)
    assert point.max() == pytest.approx(1.0)  # FC, closed frame on the 30 fps grid
    apex = int(np.argmax(point))
    if profile.startswith("SL"):
        assert apex == (n - 1) // 2
    else:
        assert apex < (n - 1) / 2  # closing shorter than opening
    # With blur, the shutter of the two key frames may catch the first / last moments of motion;
    # padding with open frames shows the blink never leaks further.
    padded = np.r_[np.zeros(50), hi, np.zeros(50)]
    moving = np.flatnonzero(downsample(padded, 10, blur=True) > 1e-9)
    assert moving[0] >= 5 and moving[-1] <= 5 + n - 1 and len(moving) >= n - 2


def test_nc_model_blinks_keep_their_amplitude_and_exemplars_differ() -> None:
    model, real = blink_data()
    nc = [
        blink_curve(
            "model", duration_frames=9, amplitude="NC", exemplar=e, model=model, real=list(real)
        ).max()
        for e in range(1, 11)
    ]
    assert min(nc) < 0.999 and max(nc) <= 1.0 + model.tolerance
    a = blink_curve("model", duration_frames=9, exemplar=1, model=model, real=list(real))
    b = blink_curve("model", duration_frames=9, exemplar=2, model=model, real=list(real))
    assert not np.allclose(a, b)
    with pytest.raises(ValueError, match="profile"):
        blink_curve("cubic", model=model, real=list(real))


@pytest.mark.parametrize("name", ["photoreal", "cartoon"])
def test_eye_proportions_of_the_thesis_setup(name: str) -> None:
    # Ch2 §2.3: inter-ocular distance 6 cm, maximum inter-eyelid distance about 1.1 cm.
    from perceptlab.stimuli.schematic.face import (
        CHARACTERS,
        INTEROCULAR_FRACTION,
        OPENING_PER_INTEROCULAR,
        EyeRegion,
    )

    face = EyeRegion(CHARACTERS[name], 480, 640)
    img = face.draw(blink=0.0)
    dark = img.sum(axis=2) < 90
    cols = np.flatnonzero(dark.any(axis=0))
    left, right = cols[cols < 320], cols[cols >= 320]
    iod = right.mean() - left.mean()
    assert iod / 640 == pytest.approx(INTEROCULAR_FRACTION, abs=0.005)
    # The opening at the eye's centre: the rows showing the eyeball (iris, pupil, sclera).
    c = CHARACTERS[name]
    column = img[:, int(round(left.mean()))].astype(int)
    ball = [np.array(c.iris), np.array(c.sclera), np.array((15, 12, 12))]
    rows = np.flatnonzero(np.min([np.abs(column - k).sum(axis=1) for k in ball], axis=0) < 40)
    opening = rows.max() - rows.min() + 1
    assert opening / iod == pytest.approx(OPENING_PER_INTEROCULAR, rel=0.08)
    assert 1.1 / 6 == OPENING_PER_INTEROCULAR


def test_the_cartoon_has_no_horizontal_lower_lid_motion() -> None:
    # Ch2 §2.3.3: "the Cartoon was not capable of horizontal lower lid motion".
    from perceptlab.stimuli.pipeline.render import MODELS

    clip = MODELS["blink"](
        "c", {"model": "blink", "character": "cartoon"}, fps=30, width=64, height=48
    )
    assert clip.curve["lower_lid_dx"].max() == 0 and clip.curve["lower_lid_dy"].max() > 0.5
    photo = MODELS["blink"]("p", {"model": "blink"}, fps=30, width=64, height=48)
    assert photo.curve["lower_lid_dx"].max() > 0.5
    for motion in ("both", "horizontal"):
        with pytest.raises(ValueError, match="'lower_lid'.*horizontally"):
            MODELS["blink"](
                "c",
                {"model": "blink", "character": "cartoon", "lower_lid": motion},
                fps=30,
                width=64,
                height=48,
            )


def test_exemplars_random_recorded_and_model_matched_from_a_pool_of_100() -> None:
    from perceptlab.stimuli.models.blinks import POOL_SIZE, exemplars

    model, real = blink_data()
    real = list(real)
    chosen = exemplars(model, real, seed=0)
    assert POOL_SIZE == 100 and chosen.pool_valid <= 100
    # Recorded exemplars: a random draw without replacement (Ch2 §2.3.1), fixed by the seed.
    assert sorted(chosen.real) == list(range(len(real)))
    assert list(chosen.real) != list(range(len(real)))
    assert exemplars(model, real, seed=0).real == chosen.real
    assert exemplars(model, real, seed=1).real != chosen.real
    # Model exemplars "selected for duration and closing amplitude": matched to the recorded
    # ones far better than the pool in its generated order would be.
    twenty = range(20)
    dur = np.array([len(real[chosen.real[k]]) - 1 for k in twenty], float)
    amp = np.array([real[chosen.real[k]].max() for k in twenty])
    m_dur = np.array([c + o for _, c, o in chosen.model[:20]])
    m_amp = np.array([b.max() for b, _, _ in chosen.model[:20]])
    assert np.abs(m_dur - dur).mean() < 0.5 * np.abs(m_dur - dur.mean()).mean() + 1
    assert np.corrcoef(m_dur, dur)[0, 1] > 0.8 and np.corrcoef(m_amp, amp)[0, 1] > 0.5
    # The 'real' profile of exemplar k is that recorded blink.
    w = blink_curve("real", amplitude="NC", exemplar=3, model=model, real=real)
    assert np.array_equal(w, real[chosen.real[2]])
    with pytest.raises(ValueError, match="exemplar"):
        blink_curve("model", exemplar=len(chosen.model) + 1, model=model, real=real)


def test_the_synthetic_eyelid_recording_has_the_thesis_counts() -> None:
    # Ch2 §2.2.3: "49 blinks from one male actor, collected over a six-minute period" (8.2 per
    # minute, §2.2.2); "the first five dimensions (representing 98% variance)".
    model, real = blink_data()
    assert len(real) == 49
    assert model.n_components == 5 and np.cumsum(model.explained)[4] >= 0.98
