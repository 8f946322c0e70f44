"""Item 1 of the thesis's stimuli: head motion never varies with the manipulated factor.

Ch3 §3.3 kept "the originally recorded head and torso motion" across the space × time conditions
(§3.4 worries that linearising "may be desynchronizing the facial expressions from the head
motions"); Ch4 §4.3.2: "the head motion for the model and ease-in/ease-out condition were
identical and proportional to the model smile profile". Checked on the curve CSVs the build writes.
"""

from __future__ import annotations

import csv
from collections import defaultdict
from pathlib import Path

import numpy as np
import pytest
from helpers.paths import ROOT
from perceptlab.stimuli.pipeline.build import ClipSpec, build_clips
from perceptlab.stimuli.pipeline.clip import read_curve_csv

EXPERIMENTS = ROOT / "experiments"


def _rows(name: str) -> list[dict[str, str]]:
    with (EXPERIMENTS / f"{name}.csv").open(newline="") as fh:
        return list(csv.DictReader(fh))


def _spec(row: dict[str, str]) -> ClipSpec:
    make = {k[5:]: v for k, v in row.items() if k.startswith("make.") and v != ""}
    return ClipSpec(row["id"], row["file"], {}, make)


def _groups(name: str, varying: tuple[str, ...]) -> dict[tuple, list[dict[str, str]]]:
    """Stimuli that differ only in the ``varying`` make keys (the manipulated factor)."""
    groups: dict[tuple, list[dict[str, str]]] = defaultdict(list)
    for row in _rows(name):
        key = tuple(
            sorted((k, v) for k, v in row.items() if k.startswith("make.") and k[5:] not in varying)
        )
        groups[key].append(row)
    return groups


def _pitch(tmp_path: Path, rows: list[dict[str, str]]) -> dict[str, np.ndarray]:
    manifest = build_clips([_spec(r) for r in rows], tmp_path, width=64, height=48, progress=False)
    with manifest.open(newline="") as fh:
        built = {r["stimulus"]: r for r in csv.DictReader(fh)}
    return {s: read_curve_csv(tmp_path / r["curve"])["head_pitch_deg"] for s, r in built.items()}


@pytest.mark.slow
@pytest.mark.parametrize("sample", ["1", "3"])
def test_the_four_space_time_conditions_of_a_recording_share_one_head_track(
    tmp_path: Path, sample: str
) -> None:
    groups = _groups("smile-linearity-head", ("space", "time"))
    assert len(groups) == 12 and all(len(g) == 4 for g in groups.values())
    group = next(
        g
        for g in groups.values()
        if g[0]["make.sample"] == sample and g[0]["make.smile_type"] == "spontaneous"
    )
    assert {(r["make.space"], r["make.time"]) for r in group} == {
        (s, t) for s in ("nonlinear", "linear") for t in ("nonlinear", "linear")
    }
    tracks = list(_pitch(tmp_path, group).values())
    assert np.abs(tracks[0]).max() > 5  # there is head motion, up to 12° + 3° at the peak
    for other in tracks[1:]:
        assert np.abs(other - tracks[0]).max() < 0.01


@pytest.mark.slow
def test_model_and_ease_twins_share_the_model_profiles_head_track(tmp_path: Path) -> None:
    rows = [r for r in _rows("smile-model") if r["make.head_motion"] == "with"]
    twins = [r for r in rows if r["make.smile_type"] in ("model", "ease")]
    groups = _groups("smile-model", ("smile_type",))
    pairs = [[r for r in g if r["make.smile_type"] in ("model", "ease")] for g in groups.values()]
    assert len(pairs) == 6 and all(len(p) == 2 for p in pairs)  # 3 samples × with/without
    assert len(twins) == 6
    pitch = _pitch(tmp_path, twins)
    for pair in pairs:
        if pair[0]["make.head_motion"] != "with":
            continue
        a, b = (pitch[r["id"]] for r in pair)
        assert np.abs(a).max() > 5 and np.abs(a - b).max() < 0.01


@pytest.mark.slow
def test_ch4_exp2_tracks_follow_the_model_sample_not_the_character_or_type(tmp_path: Path) -> None:
    rows = [r for r in _rows("smile-model-characters") if r["make.sample"] == "5"]
    assert len(rows) == 6  # 3 characters × model/ease
    tracks = list(_pitch(tmp_path, rows).values())
    for other in tracks[1:]:
        assert np.abs(other - tracks[0]).max() < 0.01


@pytest.mark.slow
def test_different_recordings_and_samples_get_different_tracks(tmp_path: Path) -> None:
    specs = [
        ClipSpec(f"s{k}", f"s{k}.mp4", {}, {"model": "smile", "smile_type": "model", "sample": k})
        for k in (1, 2)
    ]
    manifest = build_clips(specs, tmp_path, width=64, height=48, progress=False)
    with manifest.open(newline="") as fh:
        curves = [read_curve_csv(tmp_path / r["curve"]) for r in csv.DictReader(fh)]
    a, b = (c["head_pitch_deg"] for c in curves)
    n = min(len(a), len(b))
    assert np.abs(a[:n] - b[:n]).max() > 1.0
