"""Parallel clip builds: worker processes give the serial build's bytes, name a failing clip,
and survive a worker that dies."""

from __future__ import annotations

import csv
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest
from helpers.paths import ROOT
from perceptlab.stimuli.pipeline import render
from perceptlab.stimuli.pipeline.build import ClipSpec, build_clips
from perceptlab.stimuli.pipeline.clip import Clip, read_curve_csv, standard_curve


def _manifest(path: Path) -> dict[str, dict[str, str]]:
    with path.open(newline="") as fh:
        return {row["stimulus"]: row for row in csv.DictReader(fh)}


def _mixed() -> list[ClipSpec]:
    """Both models, both renderers, both codecs, several characters (so several worker keys)."""
    smile = {"model": "smile", "smile_type": "posed", "blinks": "none", "lead_ms": 0, "tail_ms": 0}
    return [
        ClipSpec("b1", "b1.mp4", {}, {"model": "blink", "profile": "SL", "duration_frames": 7}),
        ClipSpec("b2", "b2.webm", {}, {"model": "blink", "character": "cartoon", "exemplar": 2}),
        ClipSpec("b3", "b3.mp4", {}, {"model": "blink", "render": "mesh", "exemplar": 3}),
        ClipSpec("b4", "b4.mp4", {}, {"model": "blink", "render": "mesh", "character": "cartoon"}),
        ClipSpec("s1", "s1.mp4", {}, {**smile, "sample": 1}),
        ClipSpec("s2", "s2.mp4", {}, {**smile, "sample": 2, "character": "KB", "render": "mesh"}),
        ClipSpec("p1", "p1.mp4", {}, {}),
    ]


@pytest.mark.slow
def test_a_parallel_build_gives_the_serial_builds_bytes(tmp_path: Path) -> None:
    specs = _mixed()
    serial = build_clips(specs, tmp_path / "serial", width=64, height=48, progress=False, jobs=1)
    parallel = build_clips(specs, tmp_path / "par", width=64, height=48, progress=False, jobs=3)
    a, b = _manifest(serial), _manifest(parallel)
    assert list(a) == list(b) == [s.stimulus for s in specs]  # the manifest keeps the list's order
    assert a == b
    for spec in specs:
        for name in (spec.file, Path(spec.file).with_suffix(".csv").name):
            assert (tmp_path / "serial" / name).read_bytes() == (
                tmp_path / "par" / name
            ).read_bytes(), name


def _pid_model(stimulus: str, make: dict, *, fps: int, width: int, height: int) -> Clip:
    """A test model: a grey clip whose curve records the process that drew it."""
    if stimulus == "bad":
        raise ZeroDivisionError("division by zero")
    frames = np.full((3, height, width, 3), 128, np.uint8)
    return Clip(frames, standard_curve(fps, blink=np.zeros(3), pid=np.full(3, float(os.getpid()))))


@pytest.fixture
def pid_model(monkeypatch):
    # Workers are forked from this process, so they see the model registered here.
    monkeypatch.setitem(render.MODELS, "pid", _pid_model)


@pytest.mark.slow
def test_jobs_renders_on_that_many_worker_processes_and_1_in_this_one(tmp_path, pid_model):
    specs = [ClipSpec(f"c{i}", f"c{i}.mp4", {}, {"model": "pid"}) for i in range(8)]

    def pids(folder: Path) -> set[int]:
        return {int(read_curve_csv(folder / f"c{i}.csv")["pid"][0]) for i in range(8)}

    build_clips(specs, tmp_path / "two", width=32, height=24, progress=False, jobs=2)
    two = pids(tmp_path / "two")
    assert len(two) == 2 and os.getpid() not in two
    build_clips(specs, tmp_path / "one", width=32, height=24, progress=False, jobs=1)
    assert pids(tmp_path / "one") == {os.getpid()}
    with pytest.raises(ValueError, match="jobs"):
        build_clips(specs, tmp_path / "none", progress=False, jobs=0)


def test_a_failing_clip_names_its_stimulus_and_the_others_still_build(tmp_path, pid_model):
    specs = [ClipSpec(s, f"{s}.mp4", {}, {"model": "pid"}) for s in ("a", "bad", "c", "d")]
    with pytest.raises(RuntimeError, match=r"stimulus 'bad': ZeroDivisionError: division"):
        build_clips(specs, tmp_path, width=32, height=24, progress=False, jobs=2)
    assert sorted(_manifest(tmp_path / "manifest.csv")) == ["a", "c", "d"]
    # A model's own ValueError, which names the stimulus already, reaches the caller unchanged.
    bad = [ClipSpec("x", "x.mp4", {}, {"model": "blink", "amplitude": "XX"}), *specs[:1]]
    with pytest.raises(ValueError, match=r"^stimulus 'x': .*'amplitude'"):
        build_clips(bad, tmp_path / "v", width=32, height=24, progress=False, jobs=2)


@pytest.mark.slow
def test_a_worker_that_dies_fails_its_clip_and_the_build_ends(tmp_path: Path) -> None:
    """A worker killed mid-clip (as by the kernel's out-of-memory killer): the build names that
    clip and its exit signal, builds the others and returns instead of waiting forever."""
    script = textwrap.dedent(
        """
        import os, signal, sys
        from pathlib import Path
        import numpy as np
        from perceptlab.stimuli.pipeline import render
        from perceptlab.stimuli.pipeline.build import ClipSpec, build_clips
        from perceptlab.stimuli.pipeline.clip import Clip, standard_curve

        def model(stimulus, make, *, fps, width, height):
            if stimulus == "dies":
                os.kill(os.getpid(), signal.SIGKILL)
            frames = np.zeros((3, height, width, 3), np.uint8)
            return Clip(frames, standard_curve(fps, blink=np.zeros(3)))

        render.MODELS["killer"] = model
        ids = ("a", "dies", "b", "c", "d")
        specs = [ClipSpec(s, s + ".mp4", {}, {"model": "killer"}) for s in ids]
        try:
            build_clips(specs, Path(sys.argv[1]), width=32, height=24, progress=False, jobs=2)
        except RuntimeError as exc:
            print(exc)
        """
    )
    run = subprocess.run(
        [sys.executable, "-c", script, str(tmp_path)],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert run.returncode == 0, run.stderr
    assert "stimulus 'dies': the worker process rendering it died" in run.stdout
    assert "SIGKILL" in run.stdout
    assert sorted(_manifest(tmp_path / "manifest.csv")) == ["a", "b", "c", "d"]
