"""Ordinary bad input and ordinary failures: a clear 4xx or a retryable 503, never a 500.

Each case below once crashed the server or stored a wrong value: ratings sent as strings or
booleans, timestamps near year 9999, a catch trial removed from a design that already has
data, and the database going away under a running server.
"""

from __future__ import annotations

import shutil
import uuid

import httpx
import pytest
from fastapi.testclient import TestClient
from helpers.servers import LiveServer
from perceptlab.server.config import Settings
from perceptlab.server.http.app import create_app
from perceptlab.server.store.models import Participant, Response, Trial
from sqlalchemy import create_engine, func, select, text

TOKEN = "a-dashboard-token-for-these-tests"


def _app(database_url, folder):
    settings = Settings(database_url=database_url, experiments_dir=folder, admin_token=TOKEN)
    return create_app(settings)


def _start(client, slug="demo") -> dict:
    reply = client.post(
        f"/api/e/{slug}/participants",
        json={"client_id": uuid.uuid4().hex},
        headers={"user-agent": f"browser-{uuid.uuid4().hex}"},  # not the same device
    )
    assert reply.status_code == 200, reply.text
    return reply.json()


def _body(index: int, value, **extra) -> dict:
    return {
        "trial_index": index,
        "value": value,
        "rt_ms": 700,
        "plays": 1,
        "idempotency_key": uuid.uuid4().hex,
        **extra,
    }


def _stored(client) -> int:
    with client.app.state.db.sessions() as session:
        return session.scalar(select(func.count()).select_from(Response))


@pytest.mark.parametrize("value", ["7", " 5 ", "1e0", True, 5.0, 8, 0, None])
def test_a_likert_rating_is_an_integer_on_the_scale(client, value) -> None:
    state = _start(client)
    reply = client.post(f"/api/participants/{state['token']}/responses", json=_body(0, value))
    assert reply.status_code == 422, reply.text
    assert reply.json()["detail"][0]["loc"][-1 if value is None else 0] in ("value", "body", "int")
    assert _stored(client) == 0


@pytest.mark.slow
def test_a_likert_answer_is_exported_as_an_integer(client) -> None:
    state = _start(client)
    reply = client.post(f"/api/participants/{state['token']}/responses", json=_body(0, 6))
    assert reply.status_code == 200
    with client.app.state.db.sessions() as session:
        from perceptlab.server.data.export import export_rows

        _, rows = export_rows(session, "demo")
    assert rows[0]["response"] == 6 and isinstance(rows[0]["response"], int)


@pytest.mark.parametrize(
    "moment", ["9999-12-31T23:00:00-14:00", "0001-01-01T00:00:00+14:00", "1970-01-01T00:00:00Z"]
)
def test_timestamps_out_of_range_are_refused(client, moment) -> None:
    state = _start(client)
    body = _body(0, 4, responded_at=moment)
    reply = client.post(f"/api/participants/{state['token']}/responses", json=body)
    assert reply.status_code == 422, reply.text
    assert reply.json()["detail"][0]["loc"][-1] == "responded_at"
    event = {"kind": "focus_lost", "client_time": moment}
    assert client.post(f"/api/participants/{state['token']}/events", json=event).status_code == 422
    assert _stored(client) == 0


def _catch_index(client, token: str) -> int:
    with client.app.state.db.sessions() as session:
        return session.scalar(
            select(Trial.index)
            .join(Participant)
            .where(Participant.token == token, Trial.catch.is_(True))
        )


@pytest.mark.slow
def test_a_removed_catch_trial_leaves_the_dashboard_up(database_url, experiments_dir, tmp_path):
    folder = tmp_path / "experiments"
    folder.mkdir()
    design = folder / "quality-test.yaml"
    shutil.copy(experiments_dir / "quality-test.yaml", design)
    shutil.copytree(experiments_dir / "clips" / "quality-test", folder / "clips" / "quality-test")
    with TestClient(_app(database_url, folder)) as client:
        for rating in (2, 6, 3):
            state = _start(client, "quality-test")
            catch = _catch_index(client, state["token"])
            for trial in state["trials"]:
                value = 1 if trial["index"] == catch else rating + trial["index"] % 2
                body = _body(trial["index"], value, rating_enabled_at="2026-12-14T10:00:00Z")
                reply = client.post(f"/api/participants/{state['token']}/responses", json=body)
                assert reply.status_code == 200, reply.text
            assert client.post(f"/api/participants/{state['token']}/complete").is_success

    text_without_catch = design.read_text().replace(
        "catch_trials:\n  - {id: press-one, file: catch.mp4, answer: 1}\n", ""
    )
    assert "press-one" not in text_without_catch
    design.write_text(text_without_catch)

    with TestClient(_app(database_url, folder)) as client:  # a new version is served
        auth = {"Authorization": f"Bearer {TOKEN}"}
        assert client.get("/admin", headers=auth).status_code == 200
        summary = client.get("/admin/e/quality-test", headers=auth).json()
        assert summary["excluded"] == []  # the three passed the catch trial they saw
        assert len(summary["versions"]) == 2
        assert client.get("/admin/e/quality-test/export.csv", headers=auth).status_code == 200
        report = client.get("/admin/e/quality-test/report", headers=auth)
        assert report.status_code == 200, report.text
        assert "Traceback" not in report.text


@pytest.mark.slow
def test_the_database_going_away_gives_json_503s(database_url, experiments_dir) -> None:
    if not database_url.startswith("postgresql"):
        pytest.skip("SQLite cannot be taken away from a running server; PostgreSQL can")
    server = LiveServer(database_url, experiments_dir)
    server.start()
    try:
        state = httpx.post(f"{server.url}/api/e/demo/participants", json={"client_id": "x1"})
        token = state.json()["token"]
        name = database_url.rsplit("/", 1)[1]
        admin = create_engine(
            database_url.rsplit("/", 1)[0] + "/test", isolation_level="AUTOCOMMIT"
        )
        with admin.connect() as connection:  # the database goes away, with its connections
            connection.execute(text(f'ALTER DATABASE "{name}" ALLOW_CONNECTIONS false'))
            connection.execute(
                text(
                    "SELECT pg_terminate_backend(pid) FROM pg_stat_activity "
                    "WHERE datname = :name AND pid <> pg_backend_pid()"
                ),
                {"name": name},
            )
        try:
            reply = httpx.post(
                f"{server.url}/api/participants/{token}/responses", json=_body(0, 4), timeout=30
            )
            assert reply.status_code == 503, reply.text
            assert reply.headers["content-type"] == "application/json"
            assert reply.json()["detail"][0]["type"] == "unavailable"
            assert "your answers are kept" in reply.json()["detail"][0]["msg"]
            assert int(reply.headers["retry-after"]) >= 1
            assert "frame-ancestors" in reply.headers["content-security-policy"]
            assert httpx.get(f"{server.url}/e/demo").status_code == 200  # the page still loads
        finally:
            with admin.connect() as connection:
                connection.execute(text(f'ALTER DATABASE "{name}" ALLOW_CONNECTIONS true'))
            admin.dispose()
        again = httpx.post(f"{server.url}/api/participants/{token}/responses", json=_body(0, 4))
        assert again.status_code == 200, again.text  # and it recovers by itself
    finally:
        server.stop()
