"""Exports are safe to open in a spreadsheet (OWASP's "CSV injection").

A participant sends formulas where they can write text (the panel's STUDY_ID and SESSION_ID,
a questionnaire answer, the calibration's `browser`, their User-Agent) and the experimenter
writes one as a decision's reason; every CSV the platform writes (the dashboard's download,
``perceptlab export``, ``participants`` and ``codes``, as CSV or TSV) is then read back as a
spreadsheet reads it, cell by cell: none starts a formula, a number stays a number. The JSON
exports and the Psych-DS dataset keep the exact text.
"""

from __future__ import annotations

import csv
import io
import json
import uuid
from pathlib import Path

import pytest
from helpers.clips import build_design_clips
from helpers.taking_part import app_client, backdate, participant, started
from perceptlab.server.cli import main
from perceptlab.server.config import get_settings
from perceptlab.server.data.spreadsheet import neutralised

DESIGN = """\
slug: sheet-test
title: Spreadsheet safety test
recruitment: prolific
completion_code: C0MPL3TE
withdrawal: keep
scale: {type: likert, points: 7}
questions:
  - {name: word, text: "A word you like", type: text, max_length: 200}
  - {name: note, text: "Anything else", type: text, max_length: 200, required: false}
  - {name: score, text: "A number", type: number, min: -10, max: 10}
factors:
  - {name: profile, levels: [model, linear]}
stimuli:
  - {id: x-model, file: x-model.mp4, levels: {profile: model}}
  - {id: x-linear, file: x-linear.mp4, levels: {profile: linear}}
calibration: {clip_width_cm: 8}
clips: {dir: clips, width: 64, height: 48}
"""
SLUG = "sheet-test"
TOKEN = "sheet-admin-token-0123456789abcdef"
FORMULA = '=HYPERLINK("https://attacker.invalid/?d="&A2&B2,"x")'
COMMAND = "+cmd|' /C calc'!A0"
# What a spreadsheet runs as a formula when a cell starts with it (OWASP's list).
STARTS = ("=", "+", "-", "@", "\t", "\r")
PID = "6a1f0c9e2b3d4e5f60718293"


@pytest.fixture(scope="module")
def experiments(tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp("sheet") / "experiments"
    folder.mkdir()
    (folder / f"{SLUG}.yaml").write_text(DESIGN)
    build_design_clips(folder / f"{SLUG}.yaml")
    return folder


@pytest.fixture
def taken(database_url, experiments, monkeypatch):
    """A completed Prolific session full of formulas, with the experimenter's decision on it;
    the client stays open for the dashboard's downloads."""
    client = app_client(database_url, experiments, admin_token=TOKEN)
    with client:
        panel = {"STUDY_ID": FORMULA, "SESSION_ID": COMMAND}
        body = {"client_id": uuid.uuid4().hex, "panel": {"PROLIFIC_PID": PID, **panel}}
        reply = client.post(
            f"/api/e/{SLUG}/participants", json=body, headers={"User-Agent": FORMULA}
        )
        assert reply.status_code == 200, reply.text
        state = reply.json()
        api = f"/api/participants/{state['token']}"
        answers = {"word": FORMULA, "note": "-0.5", "score": -1}
        assert client.post(f"{api}/answers", json={"answers": answers}).is_success
        calibration = {"px_per_cm": 37.8, "screen_width": 1920, "screen_height": 1080}
        calibration |= {"device_pixel_ratio": 1.0, "browser": FORMULA}
        assert client.post(f"{api}/calibration", json=calibration).status_code == 204
        for value, trial in enumerate(state["trials"], start=3):
            response = {"trial_index": trial["index"], "value": value, "rt_ms": 900, "plays": 1}
            response["idempotency_key"] = uuid.uuid4().hex
            assert client.post(f"{api}/responses", json=response).is_success
        backdate(client, state, minutes=5)  # as long as its clips take
        assert client.post(f"{api}/complete").status_code == 200
        other = started(client, SLUG, prolific=uuid.uuid4().hex[:24], STUDY_ID="-2")
        assert other["token"]
        decision = {"participant": participant(client, state).id, "decision": "exclude"}
        decision["reason"] = FORMULA
        decided = client.post(f"/admin/e/{SLUG}/decisions", json=decision, headers=_admin())
        assert decided.status_code == 200, decided.text
        monkeypatch.setenv("DATABASE_URL", database_url)
        get_settings.cache_clear()
        yield client
    get_settings.cache_clear()


def _admin() -> dict[str, str]:
    return {"Authorization": f"Bearer {TOKEN}"}


def _cli(tmp_path: Path, *args: str) -> str:
    out = tmp_path / f"{uuid.uuid4().hex}.out"
    assert main([*args, "-o", str(out)]) == 0
    return out.read_text(encoding="utf-8")


def _is_number(cell: str) -> bool:
    try:
        float(cell)
    except ValueError:
        return False
    return True


def _cells(text: str, delimiter: str = ",") -> list[str]:
    """Every cell as a spreadsheet reads the file (quotes undone, one cell per field)."""
    return [cell for row in csv.reader(io.StringIO(text), delimiter=delimiter) for cell in row]


def _csv_outputs(client, tmp_path: Path) -> dict[str, tuple[str, str]]:
    download = client.get(f"/admin/e/{SLUG}/export.csv", headers=_admin())
    assert download.status_code == 200, download.text
    pilots = client.get(f"/admin/e/{SLUG}/export.csv?include_pilot=true", headers=_admin())
    return {
        "dashboard export.csv": (download.text, ","),
        "dashboard export.csv with pilots": (pilots.text, ","),
        "perceptlab export": (_cli(tmp_path, "export", SLUG), ","),
        "perceptlab participants": (_cli(tmp_path, "participants", SLUG), ","),
        "perceptlab codes": (_cli(tmp_path, "codes", SLUG), "\t"),
        "perceptlab codes --format csv": (_cli(tmp_path, "codes", SLUG, "--format", "csv"), ","),
    }


def test_no_csv_cell_starts_a_formula(taken, tmp_path):
    outputs = _csv_outputs(taken, tmp_path)
    for name, (text, delimiter) in outputs.items():
        cells = _cells(text, delimiter)
        running = [c for c in cells if c.startswith(STARTS) and not _is_number(c)]
        assert running == [], name
    # Each text is there, quoted, where its export has it: none was dropped.
    export = _cells(outputs["perceptlab export"][0])
    assert {"'" + FORMULA, "'" + COMMAND} <= set(export)
    assert export.count("'" + FORMULA) == 2 * 2  # STUDY_ID and the reason, on both trials
    people = _cells(outputs["perceptlab participants"][0])
    # STUDY_ID, the reason, the calibration's browser, the User-Agent, the answer
    assert people.count("'" + FORMULA) == 5 and "'" + COMMAND in people
    assert {"-0.5", "-1", "-2"} <= set(people)  # numbers (and a text that is one) as they were
    assert "'" + COMMAND in _cells(*outputs["perceptlab codes"])
    assert outputs["dashboard export.csv"][0] == outputs["perceptlab export"][0]


def test_json_and_psychds_keep_the_exact_text(taken, tmp_path):
    download = taken.get(f"/admin/e/{SLUG}/export.json", headers=_admin()).json()
    exported = json.loads(_cli(tmp_path, "export", SLUG, "--format", "json"))
    assert exported == download
    row = exported["rows"][0]
    assert (row["STUDY_ID"], row["SESSION_ID"], row["decision_reason"]) == (
        FORMULA,
        COMMAND,
        FORMULA,
    )
    people = json.loads(_cli(tmp_path, "participants", SLUG, "--format", "json"))["rows"]
    (person,) = [p for p in people if p["SESSION_ID"] == COMMAND]
    assert person["word"] == person["calibration_browser"] == person["user_agent"] == FORMULA
    assert (person["note"], person["score"]) == ("-0.5", -1)
    (code,) = json.loads(_cli(tmp_path, "codes", SLUG, "--format", "json"))["rows"]
    assert code["STUDY_ID"] == FORMULA
    dataset = tmp_path / "dataset"
    assert main(["export", SLUG, "--format", "psych-ds", "-o", str(dataset)]) == 0
    table = dataset / "data" / "study-sheettest_description-participants_data.csv"
    rows = list(csv.DictReader(io.StringIO(table.read_text(encoding="utf-8"))))
    (person,) = [p for p in rows if p["SESSION_ID"] == COMMAND]
    assert person["word"] == person["user_agent"] == person["STUDY_ID"] == FORMULA


@pytest.mark.parametrize(
    ("value", "cell"),
    [
        ("=1+1", "'=1+1"),
        ("@SUM(A1)", "'@SUM(A1)"),
        ("\t=1", "'\t=1"),
        ("\r=1", "'\r=1"),
        ("-1+1", "'-1+1"),
        ("+A1", "'+A1"),
        ("-", "'-"),
        ("-1", "-1"),  # a text that is a number: no formula, kept
        ("-0.5", "-0.5"),
        ("+2e3", "+2e3"),
        (-1, -1),  # numbers are never touched
        (-0.5, -0.5),
        ("a=1", "a=1"),
        ("", ""),
        (None, None),
    ],
)
def test_a_cell_is_neutralised_only_when_it_would_start_a_formula(value, cell):
    assert neutralised(value) == cell
