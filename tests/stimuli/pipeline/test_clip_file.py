"""render_clip: the bytes build_clips writes, from the make alone, written atomically; blinks of
fractional durations (multiples of 0.1 frame)."""

from __future__ import annotations

import hashlib
import threading

import numpy as np
import pytest
from perceptlab.stimuli.pipeline.blink_clip import render_blink
from perceptlab.stimuli.pipeline.build import ClipSpec, build_clips
from perceptlab.stimuli.pipeline.clip_file import render_clip
from perceptlab.stimuli.pipeline.padding import natural_size

SMALL = {"fps": 30, "width": 32, "height": 32}


def _half_closed_ms(curve: dict[str, np.ndarray], fps: int = 30) -> float:
    """How long the blurred closure stays at or above 0.5 (crossings interpolated linearly)."""
    w, t = curve["blink_shutter"], np.arange(len(curve["blink_shutter"])) * 1000.0 / fps
    above = np.flatnonzero(w >= 0.5)
    i, j = above[0], above[-1]
    up = t[i - 1] + (0.5 - w[i - 1]) / (w[i] - w[i - 1]) * (t[i] - t[i - 1])
    down = t[j] + (w[j] - 0.5) / (w[j] - w[j + 1]) * (t[j + 1] - t[j])
    return float(down - up)


@pytest.mark.parametrize("profile", ["model", "real", "SL", "AL", "SL-ease", "AL-ease"])
@pytest.mark.parametrize("exemplar", [1, 2, 3])
def test_a_7_5_frame_blink_lies_between_the_7_and_8_frame_ones(profile, exemplar):
    curves = {
        n: render_blink(
            "b",
            {"model": "blink", "profile": profile, "duration_frames": n, "exemplar": exemplar},
            fps=30,
            width=16,
            height=16,
        ).curve
        for n in (7, 7.5, 8)
    }
    half = {n: _half_closed_ms(c) for n, c in curves.items()}
    area = {n: float(c["blink_shutter"].sum()) for n, c in curves.items()}  # closure x frames
    assert half[7] < half[7.5] < half[8], half
    assert area[7] < area[7.5] < area[8], area
    # Closed on a clip frame, as for whole durations: the unblurred curve reaches 1 there.
    assert curves[7.5]["blink"].max() == pytest.approx(1.0) or profile.startswith("SL")


def test_whole_durations_are_the_same_whatever_their_spelling():
    clips = [
        render_blink("b", {"model": "blink", "duration_frames": d}, fps=30, width=16, height=16)
        for d in (9, 9.0, "9", "9.0")
    ]
    for clip in clips[1:]:
        assert np.array_equal(clip.frames, clips[0].frames)
        assert all(np.array_equal(clip.curve[k], clips[0].curve[k]) for k in clip.curve)


@pytest.mark.parametrize("value", [7.25, 7.05, "seven", 2.5, 61, "nan"])
def test_other_durations_are_rejected_naming_the_stimulus_and_key(value):
    with pytest.raises(ValueError, match=r"stimulus 'b9': make key 'duration_frames'"):
        render_blink(
            "b9", {"model": "blink", "duration_frames": value}, fps=30, width=16, height=16
        )


@pytest.mark.slow
@pytest.mark.parametrize(
    "make",
    [
        {"model": "blink", "profile": "SL", "duration_frames": 8.5},
        {"model": "smile", "smile_type": "model", "sample": 2, "lead_ms": 100, "tail_ms": 100},
        {},
    ],
)
def test_render_clip_writes_what_the_build_writes_whatever_the_stimulus_id(tmp_path, make):
    build_clips([ClipSpec("first", "x.mp4", {}, make)], tmp_path / "built", progress=False, **SMALL)
    a = render_clip(make, tmp_path / "one" / "x.mp4", **SMALL, stimulus="another")
    b = render_clip(make, tmp_path / "two" / "x.mp4", **SMALL)
    built = tmp_path / "built" / "x.mp4"
    # The build then pads its clips to one size (padding.py): the same bytes before the pad.
    unpadded = built.read_bytes()[: natural_size(built)]
    assert a.path.read_bytes() == b.path.read_bytes() == unpadded
    assert a.sha256 == hashlib.sha256(unpadded).hexdigest()
    assert a.curve.read_bytes() == b.curve.read_bytes() == built.with_suffix(".csv").read_bytes()
    assert sorted(p.name for p in a.path.parent.iterdir()) == ["x.csv", "x.mp4"]  # no temp file


def test_placeholders_are_tinted_by_their_file_not_their_stimulus(tmp_path):
    a = render_clip({}, tmp_path / "a" / "s1.mp4", **SMALL, stimulus="one")
    b = render_clip({}, tmp_path / "b" / "s1.mp4", **SMALL, stimulus="two")
    c = render_clip({}, tmp_path / "a" / "s2.mp4", **SMALL, stimulus="one")
    assert a.sha256 == b.sha256 != c.sha256


def test_a_failed_render_leaves_no_file(tmp_path):
    with pytest.raises(ValueError, match=r"stimulus 'x.mp4': make key 'duration_frames'"):
        render_clip({"model": "blink", "duration_frames": 7.25}, tmp_path / "x.mp4", **SMALL)
    with pytest.raises(ValueError, match=r"'external' cannot be rendered"):
        render_clip({"model": "external"}, tmp_path / "x.mp4", **SMALL)
    assert list(tmp_path.iterdir()) == []


def test_renders_of_one_clip_at_once_leave_one_whole_file(tmp_path):
    make = {"model": "blink", "duration_frames": 7.5}
    alone = render_clip(make, tmp_path / "alone" / "x.mp4", **SMALL)
    target = tmp_path / "shared" / "x.mp4"
    errors: list[BaseException] = []

    def run() -> None:
        try:
            render_clip(make, target, **SMALL)
        except BaseException as exc:  # reported below
            errors.append(exc)

    threads = [threading.Thread(target=run) for _ in range(4)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    assert errors == []
    assert target.read_bytes() == alone.path.read_bytes()
    assert sorted(p.name for p in target.parent.iterdir()) == ["x.csv", "x.mp4"]
