"""The shipped nginx configuration (deploy/nginx.conf), run by Debian's nginx in front of
`perceptlab serve`: pages and the API through the proxy, forwarded addresses that a participant
cannot forge, and a proxy log without panel ids or tokens."""

from __future__ import annotations

import uuid

import httpx
import pytest
from helpers.servers import LiveServer, Nginx
from perceptlab.server.store.db import make_engine, make_sessionmaker
from perceptlab.server.store.models import Participant
from sqlalchemy import select

pytestmark = pytest.mark.slow  # `perceptlab serve` in a subprocess behind nginx


@pytest.fixture
def proxied(sqlite_url, experiments_dir, tmp_path):
    app = LiveServer(
        sqlite_url,
        experiments_dir,
        PERCEPTLAB_SESSION_START_BURST="3",
        PERCEPTLAB_SESSION_STARTS_PER_MINUTE="0.5",
    )
    app.start()
    try:
        proxy = Nginx(tmp_path, [app.port])
    except BaseException:
        app.stop()
        raise
    yield proxy.url, app, proxy.access_log
    proxy.stop()
    app.stop()


def test_through_the_proxy_a_forged_address_changes_nothing(proxied) -> None:
    url, app, access_log = proxied
    page = httpx.get(f"{url}/e/prolific-test?PROLIFIC_PID=PIDsecret00000000000000&STUDY_ID=S1")
    assert page.status_code == 200 and "content-security-policy" in page.headers

    def start(forged: str) -> httpx.Response:
        return httpx.post(
            f"{url}/api/e/demo/participants",
            json={"client_id": uuid.uuid4().hex},
            headers={"X-Forwarded-For": forged},
        )

    replies = [start(f"203.0.113.{n}") for n in range(5)]
    # One bucket of 3 for this one client, whatever addresses it claims.
    assert [reply.status_code for reply in replies] == [200, 200, 200, 429, 429]
    token = replies[0].json()["token"]
    assert httpx.get(f"{url}/api/participants/{token}").status_code == 200

    with make_sessionmaker(make_engine(app.database_url))() as session:
        devices = set(session.scalars(select(Participant.device)))
    assert len(devices) == 1  # the same device each time: the forged header was replaced

    log = access_log.read_text()
    assert '"GET /e/prolific-test"' in log and "/api/participants/..." in log
    assert "PIDsecret" not in log and token not in log
