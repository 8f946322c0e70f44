"""build_clips: real video files, manifest, curve CSV beside each clip, incremental rebuilds."""

from __future__ import annotations

import csv
from pathlib import Path

import imageio_ffmpeg
import numpy as np
import pytest
from perceptlab.stimuli.pipeline.build import ClipSpec, build_clips, file_sha256
from perceptlab.stimuli.pipeline.clip import read_curve_csv


def _decode(path: Path) -> np.ndarray:
    gen = imageio_ffmpeg.read_frames(str(path))
    meta = next(gen)
    width, height = meta["size"]
    frames = [np.frombuffer(f, dtype=np.uint8).reshape(height, width, 3) for f in gen]
    return np.stack(frames)


def _manifest(path: Path) -> list[dict[str, str]]:
    with path.open(newline="") as fh:
        return list(csv.DictReader(fh))


def _specs(make_b: dict | None = None) -> list[ClipSpec]:
    return [
        ClipSpec("blink-a", "blink-a.mp4", {"profile": "SL", "duration": "9"}, {}),
        ClipSpec(
            "blink-b",
            "sub/blink-b.webm",
            {"profile": "AL", "duration": "9"},
            make_b if make_b is not None else {"model": "placeholder"},
        ),
    ]


@pytest.mark.slow
def test_placeholder_clips_are_valid_video_with_manifest(tmp_path: Path) -> None:
    manifest = build_clips(_specs(), tmp_path, progress=False)
    assert manifest == tmp_path / "manifest.csv"
    rows = _manifest(manifest)
    assert [r["stimulus"] for r in rows] == ["blink-a", "blink-b"]
    assert list(rows[0])[:7] == [
        "stimulus",
        "file",
        "curve",
        "fps",
        "frames",
        "sha256",
        "spec_hash",
    ]
    assert rows[0]["profile"] == "SL" and rows[1]["duration"] == "9"
    for row in rows:
        clip = tmp_path / row["file"]
        frames_count, secs = imageio_ffmpeg.count_frames_and_secs(str(clip))
        assert frames_count == int(row["frames"]) == 36
        assert secs == pytest.approx(1.2, abs=0.05)
        frames = _decode(clip)
        assert frames.shape == (36, 240, 320, 3)
        assert file_sha256(clip) == row["sha256"]
        curve = read_curve_csv(tmp_path / row["curve"])
        assert len(curve["frame"]) == 36
        # The 9-frame blink: open keys at its first and last frame, so 7 frames off zero.
        assert curve["blink"].max() == pytest.approx(1.0)
        assert curve["blink"][0] == 0 and curve["blink"][-1] == 0
        assert int(np.count_nonzero(curve["blink"])) == 7
        # The clip shows the blink: the closed frame differs from the open one.
        closed = int(np.argmax(curve["blink"]))
        diff = np.abs(frames[closed].astype(int) - frames[0].astype(int)).mean()
        assert diff > 1.0
    # Placeholders differ between stimuli.
    a, b = (_decode(tmp_path / r["file"])[0].astype(int) for r in rows)
    assert np.abs(a - b).mean() > 1.0


def test_rebuild_is_incremental(tmp_path: Path) -> None:
    build_clips(_specs(), tmp_path, progress=False)
    a, b = tmp_path / "blink-a.mp4", tmp_path / "sub" / "blink-b.webm"
    before = (a.stat().st_mtime_ns, b.stat().st_mtime_ns)
    build_clips(_specs(), tmp_path, progress=False)
    assert (a.stat().st_mtime_ns, b.stat().st_mtime_ns) == before

    # Changing one spec re-renders only that clip (here b's levels change its spec hash).
    changed = [
        _specs()[0],
        ClipSpec("blink-b", "sub/blink-b.webm", {"profile": "AL", "duration": "11"}, {}),
    ]
    build_clips(changed, tmp_path, progress=False)
    assert a.stat().st_mtime_ns == before[0]
    assert b.stat().st_mtime_ns != before[1]
    assert _manifest(tmp_path / "manifest.csv")[1]["duration"] == "11"

    # A clip whose bytes no longer match its sha256 is rendered again.
    a.write_bytes(b"not a video")
    build_clips(changed, tmp_path, progress=False)
    assert imageio_ffmpeg.count_frames_and_secs(str(a))[0] == 36


@pytest.mark.slow
def test_different_render_parameters_rerender(tmp_path: Path) -> None:
    build_clips(_specs(), tmp_path, progress=False)
    build_clips(_specs(), tmp_path, fps=60, width=160, height=120, progress=False)
    rows = _manifest(tmp_path / "manifest.csv")
    assert all(r["fps"] == "60" for r in rows)
    frames = _decode(tmp_path / "blink-a.mp4")
    assert frames.shape == (72, 120, 160, 3)


def test_unknown_model_or_key_names_stimulus_and_key(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match=r"blink-b.*'model'"):
        build_clips(_specs({"model": "no-such-model"}), tmp_path, progress=False)
    with pytest.raises(ValueError, match=r"blink-b.*'colour'"):
        build_clips(_specs({"model": "placeholder", "colour": "red"}), tmp_path, progress=False)
    with pytest.raises(ValueError, match="width"):
        build_clips(_specs(), tmp_path, width=321, progress=False)
    dup = [_specs()[0], _specs()[0]]
    with pytest.raises(ValueError, match="duplicate"):
        build_clips(dup, tmp_path, progress=False)


def test_bad_keys_are_rejected_before_anything_renders(tmp_path: Path) -> None:
    specs = [
        ClipSpec("ok", "ok.mp4", {}, {"model": "blink"}),
        ClipSpec("bad", "bad.mp4", {}, {"model": "smile", "duration_frames": 9}),
    ]
    with pytest.raises(ValueError, match=r"'bad'.*'duration_frames'"):
        build_clips(specs, tmp_path, progress=False)
    assert not (tmp_path / "ok.mp4").exists()


@pytest.mark.slow
def test_progress_in_a_log_is_a_few_plain_lines(tmp_path: Path, capsys) -> None:
    # stderr captured by pytest is not a terminal, as in a CI log: no carriage-return redraws.
    specs = [ClipSpec(f"p{i}", f"p{i}.mp4", {}, {}) for i in range(25)]
    build_clips(specs, tmp_path, width=32, height=24)
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert "\r" not in err and 2 <= len(lines) <= 11
    assert lines[0] == "clips: 0/25 (0 rendered)" and lines[-1] == "clips: 25/25 (25 rendered)"
    build_clips(specs, tmp_path, width=32, height=24)  # all up to date: one line
    assert capsys.readouterr().err.strip().splitlines() == ["clips: 25/25 (0 rendered)"]
