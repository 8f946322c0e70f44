"""An erasure leaves nothing of the person on disk: after a withdrawal under `withdrawal:
delete` and `checkpoint`, or `perceptlab delete`, neither SQLite's database file nor its `-wal`
holds the erased Prolific id or answer text (the bytes are read, as anyone with the files
could), while the server that took them still runs."""

from __future__ import annotations

import uuid
from pathlib import Path

import pytest
from helpers.clips import build_design_clips
from helpers.taking_part import app_client, started
from perceptlab.server.store.db import checkpoint, make_engine
from perceptlab.server.store.migrate import upgrade

DESIGN = """\
slug: erase-test
title: Erasure test
recruitment: prolific
completion_code: C0MPL3TE
withdrawal: delete
scale: {type: likert, points: 7}
questions:
  - {name: word, text: "A word you like", type: text, max_length: 100}
factors:
  - {name: profile, levels: [model, linear]}
stimuli:
  - {id: e-model, file: e-model.mp4, levels: {profile: model}}
  - {id: e-linear, file: e-linear.mp4, levels: {profile: linear}}
clips: {dir: clips, width: 64, height: 48}
"""
PID = "5f3a9c0e1b2d4a6f8e7c9b01"  # Prolific's form: 24 hex characters
WORD = "zanzibar-erasure-marker"


@pytest.fixture(scope="module")
def experiments(tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp("erase") / "experiments"
    folder.mkdir()
    (folder / "erase-test.yaml").write_text(DESIGN)
    build_design_clips(folder / "erase-test.yaml")
    return folder


def _on_disk(database: Path) -> bytes:
    wal = database.with_name(database.name + "-wal")
    return database.read_bytes() + (wal.read_bytes() if wal.exists() else b"")


def test_a_withdrawal_and_a_checkpoint_leave_no_trace_in_the_files(experiments, tmp_path):
    database = tmp_path / "erase.db"
    url = f"sqlite:///{database}"
    upgrade(url)
    with app_client(url, experiments) as client:
        for _ in range(3):  # others whose rows stay, on the same pages
            started(client, "erase-test", prolific=uuid.uuid4().hex[:24])
        state = started(client, "erase-test", prolific=PID, STUDY_ID="s" * 24)
        api = f"/api/participants/{state['token']}"
        assert client.post(f"{api}/answers", json={"answers": {"word": WORD}}).is_success
        body = {"trial_index": 0, "value": 5, "rt_ms": 900, "plays": 1}
        body["idempotency_key"] = uuid.uuid4().hex
        assert client.post(f"{api}/responses", json=body).is_success
        # Stored: the bytes are there to be found (so finding none below means something).
        assert PID.encode() in _on_disk(database) and WORD.encode() in _on_disk(database)
        withdrawn = client.post(f"{api}/withdraw")
        assert withdrawn.status_code == 200, withdrawn.text
        assert withdrawn.json()["deleted"] is True
        # Read while the server runs: closing SQLite's last connection checkpoints by itself,
        # but a serving process keeps its connections open for weeks.
        with client.app.state.db.engine.connect() as connection:
            assert connection.exec_driver_sql("PRAGMA secure_delete").scalar() == 1
            assert checkpoint(connection) is True
        left = _on_disk(database)
    assert PID.encode() not in left
    assert WORD.encode() not in left
    assert state["token"].encode() not in left


def test_perceptlab_delete_leaves_no_trace_in_the_files(experiments, tmp_path, monkeypatch):
    from perceptlab.server.cli import main
    from perceptlab.server.config import get_settings

    database = tmp_path / "delete.db"
    url = f"sqlite:///{database}"
    upgrade(url)
    monkeypatch.setenv("DATABASE_URL", url)
    get_settings.cache_clear()
    with app_client(url, experiments) as client:  # the server keeps its connections open
        started(client, "erase-test", prolific=uuid.uuid4().hex[:24])
        state = started(client, "erase-test", prolific=PID)
        answers = {"answers": {"word": WORD}}
        assert client.post(f"/api/participants/{state['token']}/answers", json=answers).is_success
        assert PID.encode() in _on_disk(database)
        assert main(["delete", "erase-test", "--participant", PID]) == 0
        left = _on_disk(database)
    get_settings.cache_clear()
    assert PID.encode() not in left
    assert WORD.encode() not in left


def test_a_checkpoint_on_postgresql_does_nothing(database_url):
    engine = make_engine(database_url)
    with engine.connect() as connection:
        assert checkpoint(connection) is True
    engine.dispose()
