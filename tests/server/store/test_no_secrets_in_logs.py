"""No credential or answer in any log line while the database fails under load.

A real `perceptlab serve` (access log on) on PostgreSQL takes participants from a panel design
and a questionnaire design, and the experimenter's decisions, while another connection kills
the server's database connections again and again (`pg_terminate_backend`, as a restart or a
failover does). Every request is retried until it is stored, as the page does. Then every line
the server wrote (stdout, stderr, the access log) is searched for each participant token,
panel id, questionnaire answer, decision reason and the admin token: none is there. Before,
each database error was logged with its statement's `[parameters: ...]`.
"""

from __future__ import annotations

import secrets
import threading
import time
import uuid
from concurrent.futures import ThreadPoolExecutor

import httpx
import pytest
from helpers.postgres import fresh_postgres
from helpers.servers import LoggedServer
from perceptlab.server.store.migrate import upgrade
from sqlalchemy import create_engine, text

pytestmark = pytest.mark.slow  # `perceptlab serve` in a subprocess, under a load of its own

ADMIN_TOKEN = "logs-admin-token-" + "7" * 24
PANEL, QUESTIONS = 8, 4  # participants on prolific-test and on people-questions
KILL_EVERY_S = 0.15
# Storms of kills with calm between, as failovers come: a kill every 0.15 s without end left a
# loaded machine's slower requests (a session start, the dashboard's list) no window to commit in.
STORM_S, CALM_S = 1.5, 1.0
RETRY_FOR_S = 60


class Killer(threading.Thread):
    """Terminates every connection to the database but its own, every `KILL_EVERY_S` during a
    storm of `STORM_S`, then leaves it alone for `CALM_S`."""

    def __init__(self, database_url: str) -> None:
        super().__init__(daemon=True)
        self.name_of_db = database_url.rsplit("/", 1)[1]
        self.admin = create_engine(
            database_url.rsplit("/", 1)[0] + "/postgres", isolation_level="AUTOCOMMIT"
        )
        self.done = threading.Event()
        self.killed = 0

    def run(self) -> None:
        with self.admin.connect() as connection:
            storm_ends = time.monotonic() + STORM_S
            while not self.done.wait(KILL_EVERY_S):
                if time.monotonic() > storm_ends:
                    if self.done.wait(CALM_S):
                        break
                    storm_ends = time.monotonic() + STORM_S
                self.killed += connection.execute(
                    text(
                        "SELECT count(pg_terminate_backend(pid)) FROM pg_stat_activity "
                        "WHERE datname = :name AND pid <> pg_backend_pid()"
                    ),
                    {"name": self.name_of_db},
                ).scalar_one()
        self.admin.dispose()


def _until_stored(send, statuses: list[int]) -> httpx.Response:
    """`send()` again while the server says the database is away (503) or asks to slow down
    (429, after its Retry-After), as the page does."""
    deadline = time.monotonic() + RETRY_FOR_S
    while True:
        try:
            reply = send()
        except httpx.TransportError:
            reply = None
        wait = 0.05
        if reply is not None:
            statuses.append(reply.status_code)
            if reply.status_code not in (429, 503):
                return reply
            if reply.status_code == 429:
                wait = float(reply.headers.get("retry-after", 1))
        assert time.monotonic() < deadline, "no reply but 503s for a minute"
        time.sleep(wait)


def _take_part(url: str, slug: str, panel: dict, answers: dict, statuses: list) -> str:
    with httpx.Client(base_url=url, timeout=30) as http:
        body = {"client_id": uuid.uuid4().hex, "panel": panel, "resume_secret": "r" * 32}
        started = _until_stored(
            lambda: http.post(f"/api/e/{slug}/participants", json=body), statuses
        )
        assert started.status_code == 200, started.text
        state = started.json()
        api = f"/api/participants/{state['token']}"
        if answers:
            reply = _until_stored(
                lambda: http.post(f"{api}/answers", json={"answers": answers}), statuses
            )
            assert reply.status_code == 200, reply.text
        for trial in state["trials"]:
            response = {"trial_index": trial["index"], "value": 4, "rt_ms": 700, "plays": 1}
            response["idempotency_key"] = uuid.uuid4().hex
            reply = _until_stored(
                lambda r=response: http.post(f"{api}/responses", json=r), statuses
            )
            assert reply.status_code == 200, reply.text
            _until_stored(lambda: http.get(api), statuses)  # the page's reads, with the token
        return state["token"]


def _decide(url: str, which: int, reason: str, statuses: list) -> None:
    """The experimenter excludes the `which`-th participant of the dashboard's list."""
    headers = {"Authorization": f"Bearer {ADMIN_TOKEN}"}
    with httpx.Client(base_url=url, timeout=30, headers=headers) as http:
        listed = _until_stored(lambda: http.get("/admin/e/prolific-test/participants"), statuses)
        assert listed.status_code == 200, listed.text
        number = listed.json()["rows"][which]["participant"]
        fields = {"participant": number, "decision": "exclude", "reason": reason}
        decided = _until_stored(
            lambda: http.post("/admin/e/prolific-test/decisions", json=fields), statuses
        )
    assert decided.status_code == 200, decided.text


def test_killed_database_connections_leave_no_secret_in_any_log_line(
    postgres_server, experiments_dir, tmp_path
):
    database_url, drop = fresh_postgres(postgres_server)
    upgrade(database_url)
    server = LoggedServer(
        database_url,
        experiments_dir,
        tmp_path / "serve.log",
        "--access-log",
        PERCEPTLAB_ADMIN_TOKEN=ADMIN_TOKEN,
    )
    server.start()
    killer = Killer(database_url)
    statuses: list[int] = []
    panels = [
        {
            "PROLIFIC_PID": secrets.token_hex(12),  # Prolific's form: 24 hex digits
            "STUDY_ID": f"study{secrets.token_hex(10)}",
            "SESSION_ID": f"session{secrets.token_hex(10)}",
        }
        for _ in range(PANEL)
    ]
    answers = [{"age": 30, "nickname": f"word{secrets.token_hex(6)}"} for _ in range(QUESTIONS)]
    reasons = [f"reason {secrets.token_hex(8)}" for _ in range(4)]
    try:
        killer.start()
        with ThreadPoolExecutor(8) as pool:
            tokens = list(
                pool.map(
                    lambda job: _take_part(server.url, *job, statuses),
                    [("prolific-test", panel, {}) for panel in panels]
                    + [("people-questions", {}, items) for items in answers],
                )
            )
            list(pool.map(lambda i: _decide(server.url, i, reasons[i], statuses), range(4)))
    finally:
        killer.done.set()
        killer.join(timeout=10)
        log = server.stop()
        drop()
    assert killer.killed > 0 and statuses.count(503) > 0, "the load met no database failure"
    assert set(statuses) <= {200, 429, 503}, sorted(set(statuses))
    assert "database unavailable" in log  # the failures were logged ...
    secret_values = [
        ADMIN_TOKEN,
        *tokens,
        *(value for panel in panels for value in panel.values()),
        *(items["nickname"] for items in answers),
        *reasons,
    ]
    leaked = [value for value in secret_values if value in log]
    assert leaked == [], [line for line in log.splitlines() if any(v in line for v in leaked)][:5]


def test_a_database_error_is_logged_without_the_values_of_its_row(database_url, caplog):
    """PostgreSQL repeats a row's values in its message's DETAIL (`Key (a)=(...) already
    exists`); the log line keeps the error and the statement, not them."""
    from fastapi import FastAPI
    from fastapi.testclient import TestClient
    from perceptlab.server.http.errors import install_error_handlers
    from perceptlab.server.store.db import make_engine

    secret = f"token{secrets.token_hex(16)}"
    engine = make_engine(database_url)
    app = FastAPI()
    install_error_handlers(app)

    @app.post("/twice")
    def twice() -> None:
        with engine.begin() as connection:
            connection.execute(text("CREATE TEMPORARY TABLE seen (token TEXT UNIQUE)"))
            for _ in range(2):
                connection.execute(text("INSERT INTO seen VALUES (:token)"), {"token": secret})

    with caplog.at_level("WARNING", logger="perceptlab"), TestClient(app) as client:
        reply = client.post("/twice")
    engine.dispose()
    assert reply.status_code == 503
    (logged,) = [r.getMessage() for r in caplog.records if "database unavailable" in r.getMessage()]
    assert "UNIQUE" in logged.upper() and "INSERT INTO seen" in logged  # what went wrong, where
    assert secret not in logged
