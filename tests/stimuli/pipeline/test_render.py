"""Real clips from the blink and smile models through build_clips (decoded, not mocked)."""

from __future__ import annotations

import csv
from pathlib import Path

import imageio_ffmpeg
import numpy as np
import pytest
from helpers.paths import ROOT
from perceptlab.stimuli.pipeline.build import ClipSpec, build_clips
from perceptlab.stimuli.pipeline.clip import read_curve_csv

EXPERIMENTS = ROOT / "experiments"


def _decode(path: Path) -> np.ndarray:
    gen = imageio_ffmpeg.read_frames(str(path))
    meta = next(gen)
    w, h = meta["size"]
    return np.stack([np.frombuffer(f, dtype=np.uint8).reshape(h, w, 3) for f in gen])


def _rows(manifest: Path) -> dict[str, dict[str, str]]:
    with manifest.open(newline="") as fh:
        return {r["stimulus"]: r for r in csv.DictReader(fh)}


@pytest.mark.parametrize("duration", [7, 13])
def test_blink_clip_shows_a_blink_of_exactly_its_duration(tmp_path: Path, duration: int) -> None:
    spec = ClipSpec(
        "b",
        "b.mp4",
        {"duration": str(duration)},
        {
            "model": "blink",
            "profile": "AL-ease",
            "duration_frames": duration,
            "blur": "none",
            "onset_frame": 10,
        },
    )
    row = _rows(build_clips([spec], tmp_path, progress=False))["b"]
    frames = _decode(tmp_path / "b.mp4").astype(int)
    curve = read_curve_csv(tmp_path / row["curve"])
    assert len(frames) == int(row["frames"]) == len(curve["blink"])
    moving = np.flatnonzero(curve["blink"] > 0)
    assert moving[0] == 11 and moving[-1] == 10 + duration - 2  # keys at 10 and 10 + N − 1
    change = np.abs(frames - frames[0]).mean(axis=(1, 2, 3))
    assert np.all(change[:10] < 1.0) and np.all(change[10 + duration :] < 1.0)
    assert change[int(np.argmax(curve["blink"]))] > 10 * max(change[:10].max(), 0.1)


@pytest.mark.slow
def test_motion_blur_averages_subframes(tmp_path: Path) -> None:
    specs = [
        ClipSpec(
            k, f"{k}.mp4", {}, {"model": "blink", "profile": "SL", "duration_frames": 9, "blur": k}
        )
        for k in ("blur", "none")
    ]
    rows = _rows(build_clips(specs, tmp_path, progress=False))
    sharp = read_curve_csv(tmp_path / rows["none"]["curve"])
    blurred = read_curve_csv(tmp_path / rows["blur"]["curve"])
    assert "blink_shutter" in blurred and "blink_shutter" not in sharp
    apex = int(np.argmax(sharp["blink"]))
    assert sharp["blink"][apex] == 1.0 and blurred["blink_shutter"][apex] < 1.0
    a, b = _decode(tmp_path / "blur.mp4"), _decode(tmp_path / "none.mp4")
    diff = np.abs(a[apex].astype(int) - b[apex])
    assert diff.max() > 40 and diff.mean() > 0.3  # the shutter shows the lid in motion
    assert np.abs(a[0].astype(int) - b[0]).mean() < 0.3  # open frames agree up to the codec


@pytest.mark.slow
def test_smile_clips_webm_and_mp4_with_and_without_head_motion(tmp_path: Path) -> None:
    specs = [
        ClipSpec(
            "s-head",
            "s-head.webm",
            {},
            {"model": "smile", "smile_type": "model", "sample": 2, "character": "CP"},
        ),
        ClipSpec(
            "s-still",
            "s-still.mp4",
            {},
            {
                "model": "smile",
                "smile_type": "spontaneous",
                "space": "linear",
                "time": "nonlinear",
                "head_motion": "without",
                "character": "KB",
            },
        ),
    ]
    rows = _rows(build_clips(specs, tmp_path, width=160, height=120, progress=False))
    for sid, row in rows.items():
        frames = _decode(tmp_path / row["file"])
        assert frames.shape[1:] == (120, 160, 3) and len(frames) == int(row["frames"])
        curve = read_curve_csv(tmp_path / row["curve"])
        assert curve["smile"].max() == pytest.approx(1.0, abs=0.05)
        assert abs(curve["smile"][0]) < 0.05 and abs(curve["smile"][-1]) < 0.1
        assert curve["blink"].max() > 0.5  # a guideline blink near the offset
        peak = int(np.argmax(curve["smile"]))
        change = np.abs(frames[peak].astype(int) - frames[0])
        assert change.max() > 40 and change.mean() > 0.2  # the mouth and cheeks moved
        pitch = np.abs(curve["head_pitch_deg"]).max()
        assert (pitch > 5) if sid == "s-head" else (pitch == 0)


def test_bad_make_values_name_stimulus_and_key(tmp_path: Path) -> None:
    cases = [
        ({"model": "blink", "profile": "cubic"}, "profile"),
        ({"model": "blink", "duration_frames": "nine"}, "duration_frames"),
        ({"model": "blink", "speed": 2}, "speed"),
        ({"model": "smile", "smile_type": "laugh"}, "smile_type"),
        ({"model": "smile", "smile_type": "model", "space": "linear"}, "space"),
        ({"model": "smile", "sample": 99, "actor": "KB"}, "sample"),
        ({"model": "smile", "character": "nobody"}, "character"),
    ]
    for make, key in cases:
        with pytest.raises(ValueError, match=rf"'bad'.*'{key}'"):
            build_clips([ClipSpec("bad", "bad.mp4", {}, make)], tmp_path, progress=False)


@pytest.mark.slow
@pytest.mark.parametrize("csv_path", sorted(EXPERIMENTS.glob("*.csv")), ids=lambda p: p.stem)
def test_every_experiment_list_renders(tmp_path: Path, csv_path: Path) -> None:
    # The make.* columns of each thesis design must name a model and valid keys: render the
    # first and last stimulus small.
    with csv_path.open(newline="") as fh:
        rows = list(csv.DictReader(fh))
    makes = [k for k in rows[0] if k.startswith("make.")]
    if not makes:
        pytest.skip(f"{csv_path.name} has no make.* columns: its clips are placeholders")
    specs = [
        ClipSpec(r["id"], r["file"], {}, {k[5:]: r[k] for k in makes if r[k] != ""})
        for r in (rows[0], rows[-1])
    ]
    manifest = build_clips(specs, tmp_path, width=64, height=48, progress=False)
    assert len(_rows(manifest)) == 2


@pytest.mark.slow
def test_plot_families_writes_the_figures(tmp_path: Path) -> None:
    from perceptlab.stimuli.models.plot import plot_families

    paths = plot_families(tmp_path / "figs")
    assert [p.name for p in paths] == [
        "blink-profiles.png",
        "blink-durations.png",
        "smile-profiles.png",
        "smile-model-samples.png",
    ]
    for p in paths:
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and p.stat().st_size > 10_000


@pytest.mark.slow
def test_stimuli_plot_draws_a_single_clips_smile_and_head_curves(tmp_path: Path, capsys) -> None:
    from perceptlab.server.cli import main

    spec = ClipSpec("m", "m.mp4", {}, {"model": "smile", "smile_type": "model", "sample": 3})
    build_clips([spec], tmp_path, width=64, height=48, progress=False)
    assert main(["stimuli", "plot", str(tmp_path / "figs"), "--clip", str(tmp_path / "m.mp4")]) == 0
    png = tmp_path / "figs" / "m-curves.png"
    assert capsys.readouterr().out.strip() == str(png)
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 10_000
    assert main(["stimuli", "plot", str(tmp_path), "--clip", str(tmp_path / "none.mp4")]) == 1
    assert "curve:" in capsys.readouterr().err
