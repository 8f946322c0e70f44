"""The `perceptlab` command as a user runs it: validate, schema, schedule, stimuli build, db."""

from __future__ import annotations

import csv
import json
import re
import shutil
import subprocess
import sys
from pathlib import Path

import imageio_ffmpeg
import numpy as np
import pytest
from helpers.paths import ROOT

pytestmark = pytest.mark.slow  # each test runs `perceptlab` in a subprocess

THESIS = [
    "blink-closure",
    "blink-profiles",
    "blink-lower-lid",
    "smile-video-pretest",
    "smile-linearity-head",
    "smile-linearity-nohead",
    "smile-model",
    "smile-model-characters",
]


def perceptlab(
    *args: str, env: dict | None = None, timeout: float = 900
) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "perceptlab", *args],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
        check=False,
        timeout=timeout,
    )


def _decode_first(path: Path) -> np.ndarray:
    gen = imageio_ffmpeg.read_frames(str(path))
    meta = next(gen)
    width, height = meta["size"]
    first = np.frombuffer(next(gen), dtype=np.uint8).reshape(height, width, 3)
    gen.close()
    return first.astype(int)


def test_the_eight_thesis_designs_build_every_clip_with_the_mesh_and_validate(tmp_path):
    """`perceptlab stimuli build --render mesh` over every clip of the eight thesis designs, as
    a user builds them, at 64 × 48 (`--size`) so that the suite stays within its time on two
    cores; the mesh tests (tests/stimuli/mesh/test_mesh.py) check blinks and smiles at 320 × 240 and
    the schematic renderer builds each design's first and last stimulus in
    tests/stimuli/pipeline/test_render.py."""
    from perceptlab.server.design.loading import load_design
    from perceptlab.stimuli.mesh.views import MeshEyes, mesh_face
    from perceptlab.stimuli.schematic.face import EyeRegion, character

    folder = tmp_path / "experiments"
    folder.mkdir()
    for name in THESIS:
        for suffix in (".yaml", ".csv"):
            shutil.copy(ROOT / "experiments" / f"{name}{suffix}", folder)
    files = [str(folder / f"{name}.yaml") for name in THESIS]
    built = perceptlab(
        "stimuli", "build", "--quiet", "--render", "mesh", "--size", "64x48", *files, timeout=3600
    )
    assert built.returncode == 0, built.stderr
    # No two stimuli are one clip, but for blinks that close fully (or, at this size, all but):
    # naturally closed is fully closed for them (Ch2 Exp1: "as many as 50%" of real blinks do not).
    notes = [line for line in built.stderr.splitlines() if ": note: " in line]
    pairs = [re.search(r"note: (\S+)-FC-(\d+)\.mp4 and (\S+)-NC-(\d+)\.mp4 are", n) for n in notes]
    assert notes and all(
        p and p[1] == p[3] and p[2] == p[4] and "blink-closure.yaml: note" in n
        for p, n in zip(pairs, notes, strict=True)
    ), notes
    checked = perceptlab("validate", *files)
    assert checked.returncode == 0, checked.stderr
    assert checked.stdout.count(": ok (") == 8
    for name in THESIS:
        loaded = load_design(folder / f"{name}.yaml", check_files=False)
        with (loaded.clip_dir / "manifest.csv").open(newline="") as fh:
            rows = list(csv.DictReader(fh))
        assert [r["stimulus"] for r in rows] == [s.id for s in loaded.design.every_stimulus]
        first = _decode_first(loaded.clip_dir / rows[0]["file"])
        assert first.shape == (48, 64, 3), name
    # The clips are the mesh's: a blink clip opens on the mesh view's open eyes, and a smile
    # clip without head motion on the character's face at rest.
    blink = folder.parent / "stimuli" / "clips" / "blink-profiles"
    frame = _decode_first(blink / "model-7-photoreal-01.mp4")
    to_mesh = np.abs(frame - MeshEyes("photoreal", 48, 64).base_u8).mean()
    to_schematic = np.abs(frame - EyeRegion(character("photoreal"), 48, 64).base_u8).mean()
    assert to_mesh < 5 and to_schematic > 4 * to_mesh
    loaded = load_design(folder / "smile-linearity-nohead.yaml", check_files=False)
    spec = loaded.design.stimuli[0]
    frame = _decode_first(loaded.clip_dir / spec.file)
    rest = mesh_face(str(spec.make.get("character", "SD")), 48, 64).draw(np.zeros((7, 3)))
    assert np.abs(frame - rest).mean() < 5


def test_stimuli_build_notes_two_stimuli_that_are_one_clip(tmp_path):
    design = (ROOT / "experiments" / "demo.yaml").read_text(encoding="utf-8")
    # practice-2 made the very clip linear-13-1 is: the build says so, and still succeeds.
    same = "make: {model: blink, profile: SL, duration_frames: 13, exemplar: 1}"
    design = re.sub(r"make: \{model: blink, profile: SL, duration_frames: 11[^}]*\}", same, design)
    folder = tmp_path / "experiments"  # its clips go to tmp_path / "stimuli"
    folder.mkdir()
    (folder / "demo.yaml").write_text(design, encoding="utf-8")
    shutil.copy(ROOT / "experiments" / "demo.csv", folder)
    built = perceptlab("stimuli", "build", "--quiet", "--size", "64x48", str(folder / "demo.yaml"))
    assert built.returncode == 0, built.stderr
    assert built.stderr.splitlines() == [
        f"{folder / 'demo.yaml'}: note: linear-13-1.mp4 and practice-2.mp4 are one clip (the "
        "same bytes), seen once per stimulus; if that is not meant, give each a make of its own "
        "(a duration, an exemplar, an onset_frame)"
    ]


def test_stimuli_build_refuses_a_bad_size_or_job_count_before_building():
    for flag, value, message in (
        ("--size", "65x48", "even and >= 16"),
        ("--size", "64", "WIDTHxHEIGHT"),
        ("--jobs", "0", "at least 1"),
    ):
        result = perceptlab("stimuli", "build", flag, value, "experiments/demo.yaml")
        assert result.returncode == 2 and message in result.stderr, (value, result.stderr)


def test_validate_prints_every_problem_located_and_exits_1(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("slug: Bad Slug\ntitle: x\nscale: {type: likert, points: 12}\nstimuli: []\n")
    result = perceptlab("validate", "--no-files", str(bad))
    assert result.returncode == 1
    lines = result.stderr.strip().splitlines()
    assert any(line.startswith(f"{bad}:1:7: slug:") for line in lines)
    assert any(line.startswith(f"{bad}:3:31: scale.points:") for line in lines)
    assert "Traceback" not in result.stderr


def test_validate_a_missing_file_is_an_error_not_a_traceback(tmp_path):
    result = perceptlab("validate", str(tmp_path / "nope.yaml"))
    assert result.returncode == 1 and "No such file" in result.stderr
    assert "Traceback" not in result.stderr


def test_schema_is_a_json_schema_of_the_design():
    result = perceptlab("schema")
    schema = json.loads(result.stdout)
    assert schema["$schema"].endswith("2020-12/schema")
    assert {"slug", "title", "scale", "scales", "factors", "stimuli", "blocks"} <= set(
        schema["properties"]
    )
    assert set(schema["required"]) == {"slug", "title"}  # and `scale` or `scales`


def test_schedule_prints_the_documented_json():
    result = perceptlab(
        "schedule",
        "experiments/smile-model-characters.yaml",
        "--participants",
        "3",
        "--seed",
        "9",
        "--format",
        "json",
    )
    assert result.returncode == 0, result.stderr
    participants = json.loads(result.stdout)["participants"]
    assert [p["participant"] for p in participants] == [1, 2, 3]
    assert [p["between"]["character"] for p in participants] == ["SD", "KB", "CP"]
    trial = participants[0]["trials"][0]
    assert set(trial) == {"index", "block", "stimulus", "levels", "practice", "catch"}
    again = json.loads(
        perceptlab(
            "schedule",
            "experiments/smile-model-characters.yaml",
            "--participants",
            "3",
            "--seed",
            "9",
        ).stdout
    )
    assert again["participants"] == participants


def test_db_upgrade_reads_database_url_and_serve_refuses_an_old_database(tmp_path):
    import os

    url = f"sqlite:///{tmp_path / 'x.db'}"
    env = {**os.environ, "DATABASE_URL": url}
    serve = perceptlab("serve", "--port", "1", env=env)
    assert serve.returncode == 1 and "run 'perceptlab db upgrade' first" in serve.stderr
    upgraded = perceptlab("db", "upgrade", env=env)
    assert upgraded.returncode == 0 and url in upgraded.stdout
    assert (tmp_path / "x.db").exists()


def test_analyze_slug_runs_the_designs_analysis_on_stored_responses(tmp_path):
    """Six simulated participants through the API, then `perceptlab analyze demo --format json`."""
    import os
    import random
    import uuid

    from fastapi.testclient import TestClient
    from perceptlab.server.config import Settings
    from perceptlab.server.http.app import create_app
    from perceptlab.server.store.migrate import upgrade

    url = f"sqlite:///{tmp_path / 'a.db'}"
    upgrade(url)
    # A copy of the demo, so that its clips are built in tmp_path, not in the checkout.
    experiments = tmp_path / "experiments"
    experiments.mkdir()
    for name in ("demo.yaml", "demo.csv"):
        shutil.copy(ROOT / "experiments" / name, experiments)
    perceptlab("stimuli", "build", "--quiet", str(experiments / "demo.yaml"))
    rng = random.Random(3)
    with TestClient(create_app(Settings(database_url=url, experiments_dir=experiments))) as client:
        for _ in range(6):
            state = client.post(
                "/api/e/demo/participants", json={"client_id": uuid.uuid4().hex}
            ).json()
            for trial in state["trials"]:
                body = {
                    "trial_index": trial["index"],
                    "value": rng.randint(1, 7),
                    "rt_ms": 600,
                    "plays": 1,
                    "idempotency_key": uuid.uuid4().hex,
                    "rating_enabled_at": "2026-12-14T10:00:01.000Z",
                }
                assert client.post(
                    f"/api/participants/{state['token']}/responses", json=body
                ).is_success
            assert client.post(f"/api/participants/{state['token']}/complete").is_success
        # A seventh participant leaves after two trials: excluded, with the reason said.
        quitter = client.post("/api/e/demo/participants", json={"client_id": "quitter-1"}).json()
        for index in (0, 1):
            body = {
                "trial_index": index,
                "value": 4,
                "rt_ms": 600,
                "plays": 1,
                "idempotency_key": uuid.uuid4().hex,
            }
            assert client.post(f"/api/participants/{quitter['token']}/responses", json=body)
    env = {**os.environ, "DATABASE_URL": url, "PERCEPTLAB_EXPERIMENTS_DIR": str(experiments)}
    result = perceptlab("analyze", "demo", "--format", "json", env=env)
    assert result.returncode == 0, result.stderr
    report = json.loads(result.stdout)
    anova = {row["effect"]: row for row in report["anova"]}
    assert set(anova) == {"profile", "duration", "profile:duration"}
    # 6 participants, 3 profiles: F(2, 10); 2 durations: F(1, 5) (the design's analysis section).
    assert (anova["profile"]["df1"], anova["profile"]["df2"]) == (2, 10)
    assert (anova["duration"]["df1"], anova["duration"]["df2"]) == (1, 5)
    assert {row["effect"] for row in report["posthoc"]} == {"profile"}
    assert {row["adjust"] for row in report["posthoc"]} == {"bonferroni"}
    assert [entry["reason"] for entry in report["excluded"]] == ["session not completed"]


def test_mturk_question_prints_the_external_question_xml():
    import xml.etree.ElementTree as ET

    result = perceptlab("mturk-question", "smile-model", "--url", "https://lab.example.org/")
    assert result.returncode == 0, result.stderr
    root = ET.fromstring(result.stdout.split("?>", 1)[1])
    assert root.tag.endswith("ExternalQuestion")
    [url, height] = list(root)
    assert url.text == "https://lab.example.org/e/smile-model" and height.text == "800"
    refused = perceptlab("mturk-question", "smile-model", "--url", "lab.example.org")
    assert refused.returncode == 1 and "--url must start with https://" in refused.stderr
