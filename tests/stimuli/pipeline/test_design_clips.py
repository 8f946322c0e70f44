"""Item 5: the designs as the thesis ran them (experiments/*.yaml and .csv)."""

from __future__ import annotations

import csv
import shutil

import numpy as np
import pytest
from helpers.paths import ROOT
from perceptlab.server.design.loading import load_design
from perceptlab.server.design.schedule import between_cells, schedule
from perceptlab.stimuli.pipeline.build import ClipSpec, build_clips
from perceptlab.stimuli.schematic.face import INTEROCULAR_FRACTION

EXPERIMENTS = ROOT / "experiments"
THESIS = {
    "blink-closure": "blink",
    "blink-profiles": "blink",
    "blink-lower-lid": "blink",
    "smile-video-pretest": "smile",
    "smile-linearity-head": "smile",
    "smile-linearity-nohead": "smile",
    "smile-model": "smile",
    "smile-model-characters": "smile",
}


def design(name: str):
    return load_design(EXPERIMENTS / f"{name}.yaml", check_files=False).design


@pytest.mark.parametrize("name", sorted(THESIS))
def test_practice_clips_are_of_the_studys_kind_and_not_its_clips(name: str) -> None:
    d = design(name)
    kinds = {s.make.get("model") for s in d.stimuli}
    assert kinds == {THESIS[name]}
    assert d.practice.stimuli, "Ch2 §2.3: 'a brief practice session' before every experiment"
    study = {tuple(sorted(s.make.items())) for s in d.stimuli}
    for p in d.practice.stimuli:
        assert p.make.get("model") == THESIS[name]
        assert tuple(sorted(p.make.items())) not in study  # practice never shows a study clip
        if THESIS[name] == "smile":  # head motion as in the study
            assert p.make["head_motion"] in {s.make["head_motion"] for s in d.stimuli}


def test_each_ch4_exp2_group_practises_on_its_own_character() -> None:
    d = design("smile-model-characters")
    for cell in between_cells(d):
        practice = [t for t in schedule(d, 1, cell) if t.practice]
        assert len(practice) == 2
        chars = {
            next(p for p in d.practice.stimuli if p.id == t.stimulus).make["character"]
            for t in practice
        }
        assert chars == {cell["character"]}


def test_recruitment_and_participant_exclusion_as_the_thesis_says() -> None:
    # Mechanical Turk: Ch3 §3.2.3 (pretest), §3.3 (Exp1), §3.4.2 (Exp2 "unique ... ID"),
    # Ch4 §4.3.2 (Exp1). Ch2 says "an online participant pool", Ch4 Exp2 names no panel.
    mturk = {"smile-video-pretest", "smile-linearity-head", "smile-linearity-nohead", "smile-model"}
    for name in THESIS:
        assert (design(name).recruitment == "mturk") == (name in mturk), name
    # §3.4.2: "Different participants ... took part in Experiment 1 and Experiment 2".
    assert design("smile-linearity-nohead").exclude_participants_of == ["smile-linearity-head"]


def test_post_hoc_and_simple_effects_declared() -> None:
    declared = {name: design(name).analysis for name in THESIS}
    assert {"profile", "duration"} <= set(declared["blink-profiles"].posthoc)  # Ch2 §2.3.2
    for name in ("smile-linearity-head", "smile-linearity-nohead"):  # Ch3 §3.3.3
        assert "time:smile_type" in declared[name].posthoc and declared[name].simple == ["time"]
    assert "smile_type:head_motion" in declared["smile-model"].posthoc  # Ch4 §4.3.2
    assert "smile_type:character" in declared["smile-model-characters"].posthoc  # Ch4 §4.3.3
    for name in ("smile-model", "smile-model-characters"):
        assert declared[name].simple == ["smile_type"] and declared[name].adjust == "tukey"


@pytest.mark.parametrize("name", ["blink-closure", "blink-profiles", "blink-lower-lid"])
def test_blink_designs_show_the_inter_ocular_distance_at_6_cm(name: str) -> None:
    cal = design(name).calibration
    assert cal is not None  # Ch2 §2.3: "the inter-ocular distance equals 6 cm"
    assert cal.clip_width_cm * INTEROCULAR_FRACTION == pytest.approx(6.0, abs=0.005)


@pytest.mark.slow
def test_the_pretest_says_its_clips_are_stand_ins_and_takes_your_own_videos(tmp_path) -> None:
    d = design("smile-video-pretest")
    assert "stand-in" in d.title and "stand-in" in d.description
    text = (EXPERIMENTS / "smile-video-pretest.yaml").read_text()
    assert "make.model" in text and "external" in text  # the documented way, in the file
    # The documented way works: a video of your own under a CSV name is listed, not rendered.
    row = next(csv.DictReader((EXPERIMENTS / "smile-video-pretest.csv").open()))
    first = ClipSpec("own", "own.mp4", {}, {"model": "smile", "sample": 1, "character": "SD"})
    build_clips([first], tmp_path / "a", width=64, height=48, progress=False)
    own = tmp_path / "b" / row["file"]
    own.parent.mkdir()
    shutil.copy(tmp_path / "a" / "own.mp4", own)
    before = own.read_bytes()
    spec = ClipSpec(row["id"], row["file"], {}, {"model": "external"})
    manifest = build_clips([spec], own.parent, progress=False)
    listed = next(csv.DictReader(manifest.open()))
    assert own.read_bytes() == before and listed["frames"] != "" and listed["curve"] == ""
    assert int(listed["frames"]) > 30 and np.isclose(float(listed["fps"]), 30, atol=0.5)
    with pytest.raises(ValueError, match="'model'.*not there"):
        build_clips(
            [ClipSpec("x", "missing.mp4", {}, {"model": "external"})],
            tmp_path / "b",
            progress=False,
        )


@pytest.mark.parametrize(
    ("name", "simple", "message"),
    [
        ("smile-model", "[nope]", "'nope' names no factor"),
        ("smile-linearity-head", "[space]", "'space' is not a factor of the post hoc 'time:smile"),
    ],
)
def test_a_bad_simple_effect_is_reported(tmp_path, name, simple, message) -> None:
    from perceptlab.server.design.loading import DesignError

    text = (EXPERIMENTS / f"{name}.yaml").read_text()
    old = next(line for line in text.splitlines() if line.startswith("  simple: "))
    (tmp_path / "x.yaml").write_text(text.replace(old, f"  simple: {simple}"))
    shutil.copy(EXPERIMENTS / f"{name}.csv", tmp_path / f"{name}.csv")
    with pytest.raises(DesignError, match=rf"analysis.simple: {message}") as caught:
        load_design(tmp_path / "x.yaml", check_files=False)
    assert len(caught.value.problems) == 1
