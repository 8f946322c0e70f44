"""The Psych-DS export (`perceptlab export SLUG --format psych-ds -o DIR`) checked against the
Psych-DS specification.

No Psych-DS validator installs here, so :func:`psychds_problems` (helpers/psychds.py) applies
the rules the validator's schema states, each problem carrying the validator's issue code; the
test of the checker breaks a valid dataset in each way and expects each code.
"""

from __future__ import annotations

import csv
import io
import json
import os
import shutil
import subprocess
import sys
import uuid
from pathlib import Path

import pytest
from helpers.clips import build_design_clips
from helpers.paths import ROOT
from helpers.psychds import psychds_problems
from helpers.taking_part import app_client, backdate

pytestmark = pytest.mark.slow  # the dataset is exported by `perceptlab export` in a subprocess

DESIGN = """\
slug: psychds-test
title: Psych-DS export test
description: Two profiles rated by two groups.
recruitment: custom
custom_panel:
  id_param: pid
  params: [wave]
  completion_url: "https://panel.example/done?code={code}"
scale: {type: likert, points: 5}
factors:
  - {name: profile, levels: [model, linear]}
  - {name: character, levels: [A, B], type: between}
stimuli:
  - {id: a-model, file: a-model.mp4, levels: {profile: model, character: A}}
  - {id: a-linear, file: a-linear.mp4, levels: {profile: linear, character: A}}
  - {id: b-model, file: b-model.mp4, levels: {profile: model, character: B}}
  - {id: b-linear, file: b-linear.mp4, levels: {profile: linear, character: B}}
catch_trials:
  - {id: press-one, file: press-one.mp4, answer: 1}
calibration: {clip_width_cm: 8}
clips: {dir: clips, width: 64, height: 48}
"""
CALIBRATION = {"px_per_cm": 37.8, "screen_width": 1920, "screen_height": 1080}
CALIBRATION |= {"device_pixel_ratio": 1.0, "browser": "test browser"}


@pytest.fixture(scope="module")
def dataset(tmp_path_factory):
    """Two sessions (one complete with a calibration and an event, one with a single answer),
    exported as Psych-DS and as the tidy CSV."""
    root = tmp_path_factory.mktemp("psychds")
    folder = root / "experiments"
    folder.mkdir()
    (folder / "psychds-test.yaml").write_text(DESIGN)
    build_design_clips(folder / "psychds-test.yaml")
    url = f"sqlite:///{root / 'data.db'}"
    from perceptlab.server.store.migrate import upgrade

    upgrade(url)
    with app_client(url, folder) as client:
        states = []
        for pid, wave in (("p-one", "w1"), ("p-two", "w2")):
            body = {"client_id": uuid.uuid4().hex, "panel": {"pid": pid, "wave": wave}}
            reply = client.post("/api/e/psychds-test/participants", json=body)
            assert reply.status_code == 200, reply.text
            states.append(reply.json())
        first, second = states
        api = f"/api/participants/{first['token']}"
        assert client.post(f"{api}/calibration", json=CALIBRATION).status_code == 204
        event = {"kind": "focus_lost", "trial_index": 0, "detail": {"for_ms": 1200}}
        assert client.post(f"{api}/events", json=event).status_code == 204
        for trial in first["trials"]:
            _answer(client, first["token"], trial["index"], 5)
        backdate(client, first, minutes=5)  # a panel session must take as long as its clips
        assert client.post(f"{api}/complete").status_code == 200
        _answer(client, second["token"], second["trials"][0]["index"], 2)
    out = root / "dataset"
    env = {**os.environ, "DATABASE_URL": url}
    run = [sys.executable, "-m", "perceptlab", "export", "psychds-test"]
    done = subprocess.run(
        [*run, "--format", "psych-ds", "-o", str(out)],
        env=env,
        cwd=ROOT,
        capture_output=True,
        text=True,
        check=False,
    )
    assert done.returncode == 0, done.stderr
    tidy = subprocess.run(run, env=env, cwd=ROOT, capture_output=True, text=True, check=True)
    return out, tidy.stdout, states


def _answer(client, token: str, index: int, value: int) -> None:
    body = {
        "trial_index": index,
        "value": value,
        "rt_ms": 700,
        "plays": 1,
        "idempotency_key": uuid.uuid4().hex,
        "rating_enabled_at": "2026-12-14T10:00:00Z",
    }
    reply = client.post(f"/api/participants/{token}/responses", json=body)
    assert reply.status_code == 200, reply.text


def _table(out: Path, name: str) -> list[dict]:
    path = out / "data" / f"study-psychdstest_description-{name}_data.csv"
    return list(csv.DictReader(io.StringIO(path.read_text(encoding="utf-8"))))


def test_the_dataset_follows_the_psychds_rules(dataset):
    out, _tidy, _states = dataset
    assert psychds_problems(out) == []
    meta = json.loads((out / "dataset_description.json").read_text())
    headers = set()
    for path in (out / "data").glob("*.csv"):
        headers |= set(next(csv.reader(path.open(encoding="utf-8"))))
    # variableMeasured lists exactly the columns the files have, each once
    names = [variable["name"] for variable in meta["variableMeasured"]]
    assert len(names) == len(set(names)) and set(names) == headers
    (response,) = [v for v in meta["variableMeasured"] if v["name"] == "response"]
    assert (response["minValue"], response["maxValue"]) == (1, 5)
    assert meta["name"] == "Psych-DS export test"
    assert (out / "materials" / "design-v1.yaml").read_text().startswith("slug: psychds-test")


def test_the_files_hold_responses_trials_participants_and_events(dataset):
    out, tidy, (first, second) = dataset
    responses = _table(out, "responses")
    assert responses == list(csv.DictReader(io.StringIO(tidy)))  # the tidy export, as it is
    assert {row["response"] for row in responses} <= {"1", "2", "5"}  # Likert points, not 5.0
    trials = _table(out, "trials")
    assert len(trials) == len(first["trials"]) + len(second["trials"])
    unanswered = [row for row in trials if row["answered"] == "false"]
    assert len(unanswered) == len(second["trials"]) - 1  # the second answered one trial
    assert {row["catch"] for row in trials} == {"true", "false"}
    people = {row["wave"]: row for row in _table(out, "participants")}
    assert people["w1"]["client_id"] == "custom:p-one" and people["w1"]["pid"] == "p-one"
    assert people["w1"]["calibration_px_per_cm"] == "37.8"
    assert people["w1"]["completed_at"] and not people["w2"]["completed_at"]
    assert people["w2"]["calibration_px_per_cm"] == ""
    assert {people[w]["character"] for w in people} == {"A", "B"}  # one per between cell
    (event,) = _table(out, "events")
    assert event["kind"] == "focus_lost" and json.loads(event["detail"]) == {"for_ms": 1200}
    assert event["participant"] == people["w1"]["participant"]


@pytest.mark.parametrize(
    ("damage", "code"),
    [
        (lambda out: (out / "dataset_description.json").unlink(), "MISSING_DATASET_DESCRIPTION"),
        (lambda out: _edit_meta(out, lambda m: m.pop("@type")), "MISSING_DATASET_TYPE"),
        (
            lambda out: _edit_meta(out, lambda m: m.update({"@type": "Thing"})),
            "INCORRECT_DATASET_TYPE",
        ),
        (lambda out: _edit_meta(out, lambda m: m.pop("description")), "JSON_KEY_REQUIRED"),
        (
            lambda out: _edit_meta(out, lambda m: m["variableMeasured"].pop()),
            "CSV_COLUMN_MISSING_FROM_METADATA",
        ),
        (lambda out: _rename_first(out, "responses.csv"), "FILENAME_KEYWORD_FORMATTING_ERROR"),
        (
            lambda out: _rename_first(out, "study-x_Bad-y_data.csv"),
            "FILENAME_KEYWORD_FORMATTING_ERROR",
        ),
        (
            lambda out: _rename_first(out, "study-x_wave-1_data.csv"),
            "FILENAME_UNOFFICIAL_KEYWORD_WARNING",
        ),
        (lambda out: _append_row(out, "a,b\n"), "CSV_HEADER_LENGTH_MISMATCH"),
        (lambda out: shutil.rmtree(out / "data"), "MISSING_DATA_DIRECTORY"),
        (lambda out: (out / "dataset_description.json").write_text("{"), "JSON_INVALID"),
    ],
)
def test_the_checker_finds_each_broken_rule(dataset, tmp_path, damage, code):
    copy = tmp_path / "copy"
    shutil.copytree(dataset[0], copy)
    damage(copy)
    assert code in {found for found, _where in psychds_problems(copy)}


def _edit_meta(out: Path, change) -> None:
    path = out / "dataset_description.json"
    meta = json.loads(path.read_text())
    change(meta)
    path.write_text(json.dumps(meta))


def _rename_first(out: Path, name: str) -> None:
    first = sorted((out / "data").glob("*.csv"))[0]
    first.rename(first.with_name(name))


def _append_row(out: Path, text: str) -> None:
    first = sorted((out / "data").glob("*.csv"))[0]
    with first.open("a", encoding="utf-8") as data:
        data.write(text)


def test_psych_ds_needs_a_folder(dataset, tmp_path):
    done = subprocess.run(
        [sys.executable, "-m", "perceptlab", "export", "psychds-test", "--format", "psych-ds"],
        env={**os.environ, "DATABASE_URL": f"sqlite:///{tmp_path / 'none.db'}"},
        cwd=ROOT,
        capture_output=True,
        text=True,
        check=False,
    )
    assert done.returncode == 1 and "-o DIR" in done.stderr


def test_a_name_with_two_meanings_gives_each_with_its_files(dataset):
    meta = json.loads((dataset[0] / "dataset_description.json").read_text())
    docs = {v["name"]: v["description"] for v in meta["variableMeasured"]}
    assert docs["trial"].startswith("in responses, trials: the trial's index")
    assert "; in events: the trial the event happened in" in docs["trial"]
    assert "in participants: the participant's level of this between factor" in docs["character"]
    assert docs["profile"] == "the trial's level of this factor"  # one meaning: said once
