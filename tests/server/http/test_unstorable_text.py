"""Text a database refuses (the NUL character, which PostgreSQL's text cannot hold, and an
unpaired surrogate, which no driver can encode) is refused with a 422 that names the field, on
both databases, and nothing of the request is stored. Before, PostgreSQL failed at the insert
with a 503 "your answers are kept" that the page retried for ever, and SQLite stored it."""

from __future__ import annotations

import uuid

import pytest
from helpers.taking_part import app_client, started
from perceptlab.server.store.models import Answer, Decision, Event, Participant, Response
from sqlalchemy import func, select

TOKEN = "unstorable-admin-token-0123456789"
NUL = "before\x00after"
PID = "0a1b2c3d4e5f60718293a4b5"


@pytest.fixture
def client(database_url, experiments_dir):
    with app_client(database_url, experiments_dir, admin_token=TOKEN) as test_client:
        yield test_client


def _rows(client, model) -> int:
    with client.app.state.db.sessions() as session:
        return session.scalar(select(func.count()).select_from(model))


def _refused(reply, field: str, says: str, loc: str | None = None) -> None:
    """A 422 at `loc` (the field, `field`'s first part by default) whose message names `field`
    and says what is wrong."""
    assert reply.status_code == 422, reply.text
    (problem,) = reply.json()["detail"]
    assert problem["loc"][-1] == (loc or field.split(".")[0]), problem
    assert field in problem["msg"] and says in problem["msg"], problem


def test_a_questionnaire_answer_with_nul_is_refused(client):
    state = started(client, "people-questions")
    url = f"/api/participants/{state['token']}/answers"
    reply = client.post(url, json={"answers": {"age": 30, "nickname": NUL}})
    _refused(reply, "answers.nickname", "NUL character")
    assert _rows(client, Answer) == 0  # not even the valid age
    kept = client.post(url, json={"answers": {"age": 30, "nickname": "before after"}})
    assert kept.status_code == 200, kept.text


def test_an_unpaired_surrogate_is_refused_where_any_json_is_taken(client):
    """A typed text field refuses it already (pydantic's own check); an event's detail and the
    dashboard's actions take any JSON."""
    state = started(client, "demo")
    as_json = {"content-type": "application/json"}
    event = '{"kind": "focus_lost", "detail": {"note": "\\ud800"}}'
    reply = client.post(
        f"/api/participants/{state['token']}/events", content=event, headers=as_json
    )
    _refused(reply, "detail.note", "unpaired surrogate")
    assert _rows(client, Event) == 0
    with client.app.state.db.sessions() as session:
        number = session.scalar(select(Participant.id).where(Participant.token == state["token"]))
    decision = f'{{"participant": {number}, "decision": "exclude", "reason": "\\udc00"}}'
    headers = {"Authorization": f"Bearer {TOKEN}", **as_json}
    reply = client.post("/admin/e/demo/decisions", content=decision, headers=headers)
    _refused(reply, "reason", "unpaired surrogate")
    assert _rows(client, Decision) == 0


@pytest.mark.parametrize("form", [False, True])
def test_a_decision_reason_with_nul_is_refused(client, form):
    state = started(client, "demo")
    with client.app.state.db.sessions() as session:
        number = session.scalar(select(Participant.id).where(Participant.token == state["token"]))
    fields = {"participant": str(number), "decision": "exclude", "reason": NUL}
    headers = {"Authorization": f"Bearer {TOKEN}", "Accept": "application/json"}
    url = "/admin/e/demo/decisions"
    reply = client.post(url, data=fields, headers=headers) if form else None
    if not form:
        reply = client.post(url, json=fields, headers=headers)
    _refused(reply, "reason", "NUL character")
    assert _rows(client, Decision) == 0


def test_calibration_events_panel_ids_and_scales_with_nul_are_refused(client):
    state = started(client, "calibration-test")
    api = f"/api/participants/{state['token']}"
    calibration = {"px_per_cm": 37.8, "screen_width": 1920, "screen_height": 1080}
    calibration |= {"device_pixel_ratio": 1.0, "browser": NUL}
    _refused(client.post(f"{api}/calibration", json=calibration), "browser", "NUL character")
    with client.app.state.db.sessions() as session:
        stored = session.scalar(
            select(Participant.calibration).where(Participant.token == state["token"])
        )
    assert stored is None
    event = {"kind": "focus_lost", "detail": {"note": {"deep": [1, NUL]}}}
    _refused(client.post(f"{api}/events", json=event), "detail.note.deep", "NUL character")
    assert _rows(client, Event) == 0
    body = {"trial_index": 0, "value": 3, "rt_ms": 500, "plays": 1, "scales": {NUL: 3}}
    body["idempotency_key"] = uuid.uuid4().hex
    _refused(client.post(f"{api}/responses", json=body), "a key of scales", "NUL", "scales")
    assert _rows(client, Response) == 0
    before = _rows(client, Participant)
    start = {"client_id": uuid.uuid4().hex, "panel": {"PROLIFIC_PID": PID, "STUDY_ID": NUL}}
    reply = client.post("/api/e/prolific-test/participants", json=start)
    _refused(reply, "panel.STUDY_ID", "NUL character")
    assert _rows(client, Participant) == before
