"""What the first page says before its consent when a newcomer cannot start (`entry.py`), on
SQLite and PostgreSQL: a paused or closed study, and a panel study's link without the panel's
id, are in the config the page is rendered with; a pilot may try a paused study; a start is
refused for the same reasons."""

from __future__ import annotations

import json
import re

from perceptlab.server.participation.recruiting import set_recruiting
from perceptlab.server.store.db import make_engine, make_sessionmaker

EMBEDDED = re.compile(r'<script type="application/json" id="config">(.*?)</script>', re.S)


def entry(client, path: str) -> dict | None:
    page = client.get(path)
    assert page.status_code == 200, page.text
    return json.loads(EMBEDDED.search(page.text).group(1))["entry"]


def recruiting(settings, slug: str, action: str) -> None:
    engine = make_engine(settings.database_url)
    with make_sessionmaker(engine)() as session:
        set_recruiting(session, slug, action)
        session.commit()
    engine.dispose()


def test_a_paused_or_closed_study_says_so_on_its_page(client, settings):
    assert entry(client, "/e/people-test") is None
    recruiting(settings, "people-test", "pause")
    assert entry(client, "/e/people-test") == {"problem": "paused", "panel": None, "param": None}
    assert entry(client, "/e/people-test?pilot") is None, "a pilot may try a paused study"
    start = client.post("/api/e/people-test/participants", json={"client_id": "b" * 16})
    assert start.status_code == 403 and "paused" in start.text
    recruiting(settings, "people-test", "close")
    assert entry(client, "/e/people-test")["problem"] == "closed"
    assert entry(client, "/e/people-test?pilot")["problem"] == "closed"
    recruiting(settings, "people-test", "resume")
    assert entry(client, "/e/people-test") is None
    assert client.get("/api/e/people-test/config").json()["entry"] is None


def test_a_panel_link_without_its_id_says_where_to_open_it(client):
    expected = {"problem": "no_panel_id", "panel": "MTurk", "param": "workerId"}
    assert entry(client, "/e/mturk-test?assignmentId=A1&hitId=H1") == expected
    assert entry(client, "/e/mturk-test?workerId=&assignmentId=A1") == expected
    assert entry(client, "/e/mturk-test?workerId=AW1234&assignmentId=A1") is None
    assert entry(client, "/e/prolific-test")["param"] == "PROLIFIC_PID"
    assert entry(client, "/e/prolific-test?pilot") is None
    start = client.post("/api/e/mturk-test/participants", json={"client_id": "b" * 16})
    assert start.status_code == 403 and "workerId" in start.text
