"""What the first page says before its consent when a newcomer cannot start (`entry.py`), on
SQLite and PostgreSQL: a paused or closed study, and a panel study's link without the panel's
id, are in the config the page is rendered with; a pilot may try a paused study; a start is
refused for the same reasons. A change made elsewhere shows on pages within
`recruiting_seen.RECENT_S` and is refused by a start at once; the dashboard's, at once."""

from __future__ import annotations

import json
import re

from perceptlab.server.participation.recruiting import set_recruiting
from perceptlab.server.participation.recruiting_seen import RECENT_S, RecruitingSeen
from perceptlab.server.store.db import make_engine, make_sessionmaker

EMBEDDED = re.compile(r'<script type="application/json" id="config">(.*?)</script>', re.S)


def entry(client, path: str) -> dict | None:
    page = client.get(path)
    assert page.status_code == 200, page.text
    return json.loads(EMBEDDED.search(page.text).group(1))["entry"]


def recruiting(settings, slug: str, action: str, client=None) -> None:
    """`action` applied by another process (the command line's way); with `client`, its pages
    no longer take the state a page read a moment ago (this module's tests are about what the
    page says, but the last one)."""
    engine = make_engine(settings.database_url)
    with make_sessionmaker(engine)() as session:
        set_recruiting(session, slug, action)
        session.commit()
    engine.dispose()
    if client is not None:
        client.app.state.recruiting_seen = RecruitingSeen()


def test_a_paused_or_closed_study_says_so_on_its_page(client, settings):
    assert entry(client, "/e/people-test") is None
    recruiting(settings, "people-test", "pause", client)
    assert entry(client, "/e/people-test") == {"problem": "paused", "panel": None, "param": None}
    assert entry(client, "/e/people-test?pilot") is None, "a pilot may try a paused study"
    start = client.post("/api/e/people-test/participants", json={"client_id": "b" * 16})
    assert start.status_code == 403 and "paused" in start.text
    recruiting(settings, "people-test", "close", client)
    assert entry(client, "/e/people-test")["problem"] == "closed"
    assert entry(client, "/e/people-test?pilot")["problem"] == "closed"
    recruiting(settings, "people-test", "resume", client)
    assert entry(client, "/e/people-test") is None
    assert client.get("/api/e/people-test/config").json()["entry"] is None


def test_a_pause_made_elsewhere_reaches_pages_within_a_moment_and_starts_at_once(client, settings):
    now = [0.0]
    client.app.state.recruiting_seen = RecruitingSeen(clock=lambda: now[0])
    assert entry(client, "/e/people-test") is None  # read, and kept for other pages
    recruiting(settings, "people-test", "pause")
    now[0] += RECENT_S / 2
    assert entry(client, "/e/people-test") is None, "a page takes the state read just now"
    start = client.post("/api/e/people-test/participants", json={"client_id": "c" * 16})
    assert start.status_code == 403 and "paused" in start.text, "the start reads the row"
    now[0] += RECENT_S / 2
    assert entry(client, "/e/people-test") == {"problem": "paused", "panel": None, "param": None}
    recruiting(settings, "people-test", "resume")
    assert entry(client, "/e/people-test")["problem"] == "paused"  # read a moment ago
    now[0] += RECENT_S
    assert entry(client, "/e/people-test") is None


def test_a_panel_link_without_its_id_says_where_to_open_it(client):
    expected = {"problem": "no_panel_id", "panel": "MTurk", "param": "workerId"}
    assert entry(client, "/e/mturk-test?assignmentId=A1&hitId=H1") == expected
    assert entry(client, "/e/mturk-test?workerId=&assignmentId=A1") == expected
    assert entry(client, "/e/mturk-test?workerId=AW1234&assignmentId=A1") is None
    assert entry(client, "/e/prolific-test")["param"] == "PROLIFIC_PID"
    assert entry(client, "/e/prolific-test?pilot") is None
    start = client.post("/api/e/mturk-test/participants", json={"client_id": "b" * 16})
    assert start.status_code == 403 and "workerId" in start.text
