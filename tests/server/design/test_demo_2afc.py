"""The demo of choice trials and adaptive procedures, experiments/blink-duration-2afc.yaml: it
validates, its procedures are the issue's (durations 7-13 frames, model and SL, from short and
from long), and `perceptlab stimuli build` builds its whole grid, the fallback where rendering
is off."""

from __future__ import annotations

import subprocess
import sys

import pytest
from helpers.paths import ROOT
from perceptlab.server.design.adaptive import alternative_make, grid_clips
from perceptlab.server.design.loading import load_design

pytestmark = pytest.mark.slow  # each test runs `perceptlab` in a subprocess

DEMO = ROOT / "experiments" / "blink-duration-2afc.yaml"


def perceptlab(*args: str) -> subprocess.CompletedProcess:
    command = [sys.executable, "-m", "perceptlab", *args]
    return subprocess.run(command, cwd=ROOT, capture_output=True, text=True, check=False)


def test_the_demo_validates_and_runs_the_issues_staircases():
    done = perceptlab("validate", "--no-files", str(DEMO))
    assert done.returncode == 0, done.stdout + done.stderr
    design = load_design(DEMO, check_files=False).design
    procedures = design.adaptive.procedures
    assert {(p.levels["profile"], p.start) for p in procedures} == {
        ("model", 8), ("model", 12), ("SL", 8), ("SL", 12)
    }  # fmt: skip
    durations = set()
    for procedure in procedures:
        assert (procedure.up, procedure.down, procedure.steps) == (1, 1, [1, 0.5])
        assert (procedure.stop.reversals, procedure.stop.trials) == (6, 14)
        shorter, longer = procedure.alternatives
        assert procedure.yes_when == shorter.name  # yes: the shorter blink chosen
        for x in procedure.grid.values:
            made = [alternative_make(procedure, alt, x) for alt in (shorter, longer)]
            assert made[1]["duration_frames"] - made[0]["duration_frames"] == 2
            assert made[0]["profile"] == made[1]["profile"] == procedure.levels["profile"]
            assert made[0]["exemplar"] == made[1]["exemplar"] == 3  # one fixed exemplar
            durations |= {m["duration_frames"] for m in made}
    assert sorted(durations) == [7 + k / 2 for k in range(13)]  # 7 to 13 frames in halves
    assert design.adaptive.max_trials == 56
    assert (design.clips.fps, design.clips.width, design.clips.height) == (30, 320, 240)


def test_stimuli_build_builds_the_demos_grid(tmp_path):
    folder = tmp_path / "experiments"
    folder.mkdir()
    text = DEMO.read_text().replace("dir: ../stimuli/clips/blink-duration-2afc", "dir: clips")
    small = folder / DEMO.name  # small clips: the grid's files, not their size, are under test
    small.write_text(text.replace("width: 320", "width: 64").replace("height: 240", "height: 48"))
    done = perceptlab("stimuli", "build", str(small))
    assert done.returncode == 0, done.stdout + done.stderr
    loaded = load_design(small, check_files=False)
    files = [clip.file for clip in grid_clips(loaded.design)]
    assert len(files) == 26  # 13 durations x 2 profiles
    for file in files:
        assert (loaded.clip_dir / file).read_bytes()[4:8] == b"ftyp", file  # an MP4
