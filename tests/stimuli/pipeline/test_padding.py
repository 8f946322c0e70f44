"""A build pads its clips to one size (a `free` box in MP4, a Void element in WebM): the clips of
different lengths come out the same number of bytes, still decode frame for frame with the
bundled ffmpeg, keep their declared duration, and the manifest's sha256 is the padded file's."""

from __future__ import annotations

import csv
import subprocess
from pathlib import Path

import imageio_ffmpeg
import pytest
from perceptlab.server.catalog.clips import mp4_seconds
from perceptlab.stimuli.pipeline.build import ClipSpec, build_clips, file_sha256
from perceptlab.stimuli.pipeline.clip_file import render_clip
from perceptlab.stimuli.pipeline.padding import PAD_MIN, QUANTUM, natural_size, pad_to

SMALL = {"fps": 30, "width": 64, "height": 48}


def specs(suffix: str) -> list[ClipSpec]:
    """Blinks of three lengths: unpadded, their sizes differ."""
    return [ClipSpec(f"b{d}", f"b{d}{suffix}", {"duration": str(d)}, make(d)) for d in (9, 13, 25)]


def make(duration: int) -> dict:
    return {"model": "blink", "profile": "SL", "duration_frames": duration + 0.5}


def decodes(path: Path) -> int:
    """The number of frames ffmpeg decodes from `path`; any decoder complaint fails."""
    done = subprocess.run(
        [imageio_ffmpeg.get_ffmpeg_exe(), "-v", "error", "-i", str(path), "-f", "null", "-"],
        capture_output=True,
    )
    assert done.returncode == 0 and done.stderr == b"", done.stderr
    return imageio_ffmpeg.count_frames_and_secs(str(path))[0]


@pytest.mark.slow
@pytest.mark.parametrize("suffix", [".mp4", ".webm"])
def test_a_build_pads_its_clips_to_one_size_and_they_still_play(tmp_path, suffix):
    unpadded = {
        spec.file: render_clip(spec.make, tmp_path / "alone" / spec.file, **SMALL)
        for spec in specs(suffix)
    }
    sizes = {file: done.path.stat().st_size for file, done in unpadded.items()}
    assert len(set(sizes.values())) == 3  # what the padding hides

    manifest = build_clips(specs(suffix), tmp_path / "built", progress=False, **SMALL)
    rows = list(csv.DictReader(manifest.open()))
    built = {row["file"]: tmp_path / "built" / row["file"] for row in rows}
    (size,) = {path.stat().st_size for path in built.values()}
    assert size % QUANTUM == 0 and size >= max(sizes.values()) + PAD_MIN
    for row in rows:
        path = built[row["file"]]
        assert file_sha256(path) == row["sha256"]
        # The rendered bytes come first, untouched; the rest is the pad.
        assert path.read_bytes()[: natural_size(path)] == unpadded[row["file"]].path.read_bytes()
        assert decodes(path) == int(row["frames"]) == decodes(unpadded[row["file"]].path)
        if suffix == ".mp4":
            assert mp4_seconds(path) == mp4_seconds(unpadded[row["file"]].path)

    # A second build renders nothing and pads nothing: the same files, the same manifest.
    before = {path: path.stat().st_mtime_ns for path in built.values()}
    text = manifest.read_text()
    build_clips(specs(suffix), tmp_path / "built", progress=False, **SMALL)
    assert {path: path.stat().st_mtime_ns for path in built.values()} == before
    assert manifest.read_text() == text


def test_padding_is_recognised_and_replaced_not_stacked(tmp_path):
    clip = render_clip(make(9), tmp_path / "b.mp4", **SMALL).path
    natural = clip.stat().st_size
    assert natural_size(clip) == natural
    assert pad_to(clip, natural + 100) and clip.stat().st_size == natural + 100
    assert not pad_to(clip, natural + 100)  # already that size
    assert pad_to(clip, natural + 40)  # smaller again: the old pad is replaced
    assert clip.stat().st_size == natural + 40 and natural_size(clip) == natural
    with pytest.raises(ValueError, match="cannot be padded"):
        pad_to(clip, natural + PAD_MIN - 1)
