"""Taking part through the participant API, as the page does.

`start`, `answer` and `count` are the API tests' steps on the `client` fixture (the demo by
default); `app_client`, `begin`, `started`, `answer_all` and `finish` those of the quota,
identity and panel tests, on an app of their own; `take_part` a whole rated session on a test
client (the dashboard's and the lock's tests); `finish_on_panel` a whole panel session on a live
server, over HTTP.

`backdate` moves a session's clock back (its start and every response and event), which is how
these tests let time pass: a session that has been quiet for a while, or one that took as long
as its clips play.
"""

from __future__ import annotations

import json
import uuid
from datetime import timedelta

import httpx
from fastapi.testclient import TestClient
from perceptlab.server.config import Settings
from perceptlab.server.http.app import create_app
from perceptlab.server.store.db import make_engine, make_sessionmaker
from perceptlab.server.store.models import Event, Participant, Response
from sqlalchemy import create_engine, func, select, update
from sqlalchemy.orm import Session

# The two ways to the save: the plain JSON content type the save's own route takes, and one with
# a charset it hands on to the FastAPI route (`http/save_route.py`).
PLAIN = {"content-type": "application/json"}
HANDED_ON = {"content-type": "application/json; charset=utf-8"}


def post_answer(client, token: str, sent, headers: dict):
    """POST `sent` (a body, or bytes as they are) as the answer of `token`'s participant."""
    content = sent if isinstance(sent, bytes) else json.dumps(sent).encode()
    return client.post(f"/api/participants/{token}/responses", content=content, headers=headers)


def start(client, slug="demo", client_id=None, secret=None):
    body = {"client_id": client_id or uuid.uuid4().hex}
    if secret:
        body["resume_secret"] = secret
    reply = client.post(f"/api/e/{slug}/participants", json=body)
    assert reply.status_code == 200, reply.text
    return reply.json()


def answer(client, state, index, value=4, plays=1, key=None):
    body = {
        "trial_index": index,
        "value": value,
        "rt_ms": 812.5,
        "plays": plays,
        "idempotency_key": key or uuid.uuid4().hex,
        "shown_at": "2026-12-14T10:00:00.000Z",
        "rating_enabled_at": "2026-12-14T10:00:01.200Z",
        "responded_at": "2026-12-14T10:00:02.012Z",
    }
    return client.post(f"/api/participants/{state['token']}/responses", json=body)


def count(settings, model) -> int:
    """Rows of `model` in the database of these settings."""
    with make_sessionmaker(make_engine(settings.database_url))() as session:
        return session.scalar(select(func.count()).select_from(model))


def app_client(database_url: str, experiments_dir, **settings) -> TestClient:
    """The app with the start rate limit off for the test client (these tests start many)."""
    settings = Settings(
        database_url=database_url,
        experiments_dir=experiments_dir,
        rate_limit_exempt=["testclient"],
        **settings,
    )
    return TestClient(create_app(settings))


def begin(client, slug, *, prolific=None, browser=None, secret=None, pilot=False, **panel):
    """A start request from `browser` with these panel parameters (`prolific`: PROLIFIC_PID)."""
    body = {"client_id": browser or uuid.uuid4().hex, "panel": dict(panel)}
    if prolific is not None:
        body["panel"]["PROLIFIC_PID"] = prolific
    if secret is not None:
        body["resume_secret"] = secret
    if pilot:
        body["pilot"] = True
    return client.post(f"/api/e/{slug}/participants", json=body)


def started(client, slug, **kwargs) -> dict:
    reply = begin(client, slug, **kwargs)
    assert reply.status_code == 200, reply.text
    return reply.json()


def answer_all(client, state: dict, value: int = 4, **fields) -> None:
    """Answer every trial with `value` (and any other recorded `fields`, e.g. playback times)."""
    for trial in state["trials"]:
        body = {
            "trial_index": trial["index"],
            "value": value,
            "rt_ms": 0,
            "plays": 1,
            "idempotency_key": uuid.uuid4().hex,
            **fields,
        }
        reply = client.post(f"/api/participants/{state['token']}/responses", json=body)
        assert reply.status_code == 200, reply.text


def finish(client, state: dict):
    return client.post(f"/api/participants/{state['token']}/complete")


def take_part(client, slug: str = "demo", offset: int = 0) -> None:
    """A whole session of `slug`: started, every trial rated 1 + (index + offset) % 7 with its
    clip played to its end, completed. The ratings vary with the trial and with `offset`, so
    that a few such participants give an analysis variance to work with."""
    state = started(client, slug)
    for trial in state["trials"]:
        body = {
            "trial_index": trial["index"],
            "value": 1 + (trial["index"] + offset) % 7,
            "rt_ms": 800,
            "plays": 1,
            "idempotency_key": uuid.uuid4().hex,
            "rating_enabled_at": "2026-12-14T10:00:00Z",
        }
        assert client.post(f"/api/participants/{state['token']}/responses", json=body).is_success
    assert finish(client, state).is_success


def participant(client, state: dict) -> Participant:
    with client.app.state.db.sessions() as session:
        return session.scalar(select(Participant).where(Participant.token == state["token"]))


def backdate(client, state: dict, minutes: float) -> None:
    """Move the session's start and all its responses and events `minutes` into the past."""
    back = timedelta(minutes=minutes)
    with client.app.state.db.sessions() as session, session.begin():
        number = session.scalar(select(Participant.id).where(Participant.token == state["token"]))
        started_at = session.scalar(select(Participant.started_at).where(Participant.id == number))
        session.execute(
            update(Participant).where(Participant.id == number).values(started_at=started_at - back)
        )
        for model in (Response, Event):
            for row_id, at in session.execute(
                select(model.id, model.received_at).where(model.participant_id == number)
            ):
                session.execute(
                    update(model).where(model.id == row_id).values(received_at=at - back)
                )


def finish_on_panel(live_server, pid: str) -> None:
    """A prolific-test session for `pid`, answered and completed through the API."""
    base = f"{live_server.url}/api"
    state = httpx.post(
        f"{base}/e/prolific-test/participants",
        json={"client_id": uuid.uuid4().hex, "panel": {"PROLIFIC_PID": pid}},
    ).json()
    for trial in state["trials"]:
        body = {"trial_index": trial["index"], "value": 3, "rt_ms": 500, "plays": 1}
        body["idempotency_key"] = uuid.uuid4().hex
        assert httpx.post(f"{base}/participants/{state['token']}/responses", json=body).is_success
    engine = create_engine(live_server.database_url)
    with Session(engine) as session, session.begin():  # the clips' playing time has passed
        mine = Participant.token == state["token"]
        started = session.scalar(select(Participant.started_at).where(mine))
        moved = update(Participant).where(mine).values(started_at=started - timedelta(minutes=5))
        session.execute(moved)
    engine.dispose()
    assert httpx.post(f"{base}/participants/{state['token']}/complete").is_success
