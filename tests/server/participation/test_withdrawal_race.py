"""A withdrawal made while the page's events keep arriving succeeds, and the late events are
refused cleanly (404, the token names nobody), leaving no row behind; on SQLite an erasure leaves
nothing of the person in the database file or its WAL. On SQLite and PostgreSQL."""

from __future__ import annotations

import threading
import uuid
from pathlib import Path

from helpers.taking_part import app_client, started
from perceptlab.server.store.models import Erasure, Event, Participant, Tombstone
from sqlalchemy import func, select

EVENT = {"kind": "visibility_visible"}
# 204 stored; 404 after the erasure; 429 when the token's own limit on events is reached.
CLEAN = {204, 404, 429}


def rows(client, model) -> int:
    with client.app.state.db.sessions() as session:
        return session.scalar(select(func.count()).select_from(model))


def test_withdrawals_succeed_while_events_keep_arriving(database_url, experiments_dir):
    with app_client(database_url, experiments_dir) as client:
        withdrawals, answered = [], []
        for _ in range(15):
            token = started(client, "prolific-test", prolific=uuid.uuid4().hex[:24])["token"]
            sent, failed = threading.Semaphore(0), threading.Event()

            def send_events(token=token, sent=sent, failed=failed) -> None:
                # As the page does: events until the server says the session is gone.
                while not failed.is_set():
                    status = client.post(f"/api/participants/{token}/events", json=EVENT)
                    answered.append(status.status_code)
                    sent.release()
                    if status.status_code == 404 or status.status_code >= 500:
                        return

            threads = [threading.Thread(target=send_events) for _ in range(4)]
            for thread in threads:
                thread.start()
            for _ in range(8):  # events are arriving when the withdrawal is sent
                sent.acquire()
            withdrawals.append(client.post(f"/api/participants/{token}/withdraw"))
            if withdrawals[-1].status_code != 200:
                failed.set()  # the session is still there: its events would go on
            for thread in threads:
                thread.join()
        assert [reply.status_code for reply in withdrawals] == [200] * 15, [
            reply.text for reply in withdrawals if reply.status_code != 200
        ]
        assert set(answered) <= CLEAN, sorted(set(answered))
        assert answered.count(404) >= 15 * 4  # every sender was told, none retries forever
        assert rows(client, Participant) == 0 and rows(client, Event) == 0
        assert rows(client, Erasure) == 15 and rows(client, Tombstone) == 15


def test_an_erasure_leaves_nothing_of_the_person_in_the_sqlite_files(sqlite_url, experiments_dir):
    person = uuid.uuid4().hex[:24]
    with app_client(sqlite_url, experiments_dir) as client:
        state = started(client, "prolific-test", prolific=person, STUDY_ID="study-of-the-test")
        client.post(f"/api/participants/{state['token']}/events", json=EVENT)
        assert client.post(f"/api/participants/{state['token']}/withdraw").status_code == 200
        database = Path(sqlite_url.removeprefix("sqlite:///"))
        wal = database.with_name(database.name + "-wal")
        assert not wal.exists() or wal.stat().st_size == 0  # checkpointed and truncated
        for path in (database, wal):
            if path.exists():
                stored = path.read_bytes()
                assert person.encode() not in stored and state["token"].encode() not in stored
