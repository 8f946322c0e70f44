"""`perceptlab serve` as deployed: several workers, a reverse proxy in front.

- The access log of a 4-worker server holds no participant token, panel id or admin secret.
- The limit on session starts is one limit across workers (it lives in the database).
- Behind a trusted proxy each participant is their own client: own rate-limit bucket, own
  device hash; a cookie set over the proxy's HTTPS is `Secure`.
"""

from __future__ import annotations

import uuid
from concurrent.futures import ThreadPoolExecutor

import httpx
import pytest
from helpers.servers import LoggedServer
from perceptlab.server.store.db import make_engine, make_sessionmaker
from perceptlab.server.store.models import Participant
from sqlalchemy import select

pytestmark = pytest.mark.slow  # `perceptlab serve` with four workers in a subprocess

ADMIN_TOKEN = "deployment-admin-token-0123456789"


def test_the_access_log_of_four_workers_holds_no_secret(sqlite_url, experiments_dir, tmp_path):
    server = LoggedServer(
        sqlite_url,
        experiments_dir,
        tmp_path / "serve.log",
        "--workers",
        "4",
        PERCEPTLAB_RATE_LIMIT_EXEMPT='["127.0.0.1"]',  # the default, said since it matters here
        PERCEPTLAB_ADMIN_TOKEN=ADMIN_TOKEN,
    )
    server.start()
    pid, study, session_id = "5ec7e7005f1e2d3c4b5a6978", "STUDYsecret77", "SESSIONsecret99"
    secrets = {pid, study, session_id, ADMIN_TOKEN}
    try:
        query = f"PROLIFIC_PID={pid}&STUDY_ID={study}&SESSION_ID={session_id}"
        assert httpx.get(f"{server.url}/e/prolific-test?{query}").status_code == 200
        panel = {"PROLIFIC_PID": pid, "STUDY_ID": study, "SESSION_ID": session_id}
        for _ in range(8):  # enough requests that every worker is likely to log some
            started = httpx.post(
                f"{server.url}/api/e/prolific-test/participants",
                json={"client_id": "browser-1", "panel": panel, "resume_secret": "r" * 32},
            )
            assert started.status_code == 200, started.text
        token = started.json()["token"]
        secrets.add(token)
        body = {"trial_index": 0, "value": 3, "rt_ms": 650, "plays": 1, "idempotency_key": "k" * 12}
        assert httpx.post(f"{server.url}/api/participants/{token}/responses", json=body).is_success
        assert httpx.get(f"{server.url}/api/participants/{token}").status_code == 200
        login = httpx.post(f"{server.url}/admin/login", data={"token": ADMIN_TOKEN})
        assert login.status_code == 303
        secrets.add(login.cookies["perceptlab_admin"])
        httpx.get(f"{server.url}/admin/login?token={ADMIN_TOKEN}")  # the old way: no login
    finally:
        log = server.stop()
    assert log.count('"POST /api/e/prolific-test/participants HTTP/1.1" 200') == 8, log[-3000:]
    assert "/api/participants/…/responses" in log and "/e/prolific-test?…" in log
    leaked = [secret for secret in secrets if secret in log]
    assert leaked == [], log[-3000:]


def test_one_start_limit_across_workers(database_url, experiments_dir, tmp_path):
    server = LoggedServer(
        database_url,
        experiments_dir,
        tmp_path / "serve.log",
        "--workers",
        "2",
        PERCEPTLAB_RATE_LIMIT_EXEMPT="[]",  # the limit under test
        PERCEPTLAB_SESSION_START_BURST="3",
        PERCEPTLAB_SESSION_STARTS_PER_MINUTE="0.5",
        PERCEPTLAB_ADMIN_TOKEN=ADMIN_TOKEN,
    )
    server.start()
    try:

        def start(_: int) -> int:
            body = {"client_id": uuid.uuid4().hex}
            return httpx.post(f"{server.url}/api/e/demo/participants", json=body).status_code

        with ThreadPoolExecutor(10) as pool:
            codes = list(pool.map(start, range(10)))
    finally:
        server.stop()
    assert sorted(codes) == [200] * 3 + [429] * 7, codes


def test_behind_a_trusted_proxy_each_participant_is_their_own_client(
    database_url, experiments_dir, tmp_path
):
    server = LoggedServer(
        database_url,
        experiments_dir,
        tmp_path / "serve.log",
        "--forwarded-allow-ips",
        "127.0.0.1",
        PERCEPTLAB_RATE_LIMIT_EXEMPT="[]",  # the limit under test
        PERCEPTLAB_SESSION_START_BURST="2",
        PERCEPTLAB_SESSION_STARTS_PER_MINUTE="0.5",
        PERCEPTLAB_ADMIN_TOKEN=ADMIN_TOKEN,
    )
    server.start()
    try:

        def start(address: str) -> int:
            body = {"client_id": uuid.uuid4().hex}
            headers = {"X-Forwarded-For": address, "user-agent": "the same browser"}
            return httpx.post(
                f"{server.url}/api/e/demo/participants", json=body, headers=headers
            ).status_code

        addresses = [f"203.0.113.{n}" for n in range(1, 6)]
        assert [start(a) for a in addresses for _ in range(2)] == [200] * 10
        assert start(addresses[0]) == 429  # that participant's own bucket is empty
        assert start("198.51.100.7") == 200  # a new participant is not throttled by the others
        https = {"X-Forwarded-For": "203.0.113.9", "X-Forwarded-Proto": "https"}
        login = httpx.post(f"{server.url}/admin/login", data={"token": ADMIN_TOKEN}, headers=https)
        assert login.status_code == 303 and "Secure" in login.headers["set-cookie"]
    finally:
        server.stop()
    with make_sessionmaker(make_engine(database_url))() as session:
        devices = session.scalars(select(Participant.device)).all()
    assert len(devices) == 11 and len(set(devices)) == 6  # one per forwarded address


def test_forwarded_headers_from_an_untrusted_peer_are_ignored(
    sqlite_url, experiments_dir, tmp_path
):
    server = LoggedServer(
        sqlite_url,
        experiments_dir,
        tmp_path / "serve.log",
        "--forwarded-allow-ips",
        "192.0.2.1",  # some proxy, not us
        PERCEPTLAB_RATE_LIMIT_EXEMPT="[]",  # the limit under test
        PERCEPTLAB_SESSION_START_BURST="2",
        PERCEPTLAB_SESSION_STARTS_PER_MINUTE="0.5",
        PERCEPTLAB_ADMIN_TOKEN=ADMIN_TOKEN,
    )
    server.start()
    try:
        codes = [
            httpx.post(
                f"{server.url}/api/e/demo/participants",
                json={"client_id": uuid.uuid4().hex},
                headers={"X-Forwarded-For": f"203.0.113.{n}"},  # spoofed: one bucket still
            ).status_code
            for n in range(4)
        ]
    finally:
        server.stop()
    assert codes == [200, 200, 429, 429]
