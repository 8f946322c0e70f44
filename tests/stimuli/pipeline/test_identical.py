"""identical_clips: clips of different files with the same bytes, read off a real build."""

from __future__ import annotations

from pathlib import Path

import pytest
from perceptlab.stimuli.pipeline.build import ClipSpec, build_clips
from perceptlab.stimuli.pipeline.identical import identical_clips


def _linear(exemplar: int, **make) -> ClipSpec:
    name = f"SL-9-{exemplar:02d}" + "".join(f"-{k}{v}" for k, v in make.items())
    return ClipSpec(
        name,
        f"{name}.mp4",
        {"profile": "SL", "duration": "9"},
        {"model": "blink", "profile": "SL", "duration_frames": 9, "exemplar": exemplar, **make},
    )


@pytest.mark.slow
def test_the_five_exemplars_of_a_linear_blink_are_five_clips(tmp_path: Path) -> None:
    # Ch2 Exp2: "five exemplars each ... 100 unique blink animations". A linear profile is one
    # curve per duration, so its exemplars differ by onset alone; exemplar 5 was exemplar 1 again.
    manifest = build_clips(
        [_linear(k) for k in range(1, 6)], tmp_path, width=64, height=48, progress=False
    )
    assert identical_clips(manifest) == []


@pytest.mark.slow
def test_two_files_with_the_same_bytes_are_one_group(tmp_path: Path) -> None:
    specs = [_linear(1), _linear(2), _linear(2, onset_frame=8), _linear(3, onset_frame=8)]
    manifest = build_clips(specs, tmp_path, width=64, height=48, progress=False)
    # Exemplar 1 starts at frame 8 by default: the clips told to start there are the same clip.
    assert identical_clips(manifest) == [
        ["SL-9-01.mp4", "SL-9-02-onset_frame8.mp4", "SL-9-03-onset_frame8.mp4"]
    ]
