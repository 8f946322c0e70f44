"""An answer carries the events of its trial that waited for it (the page's `played` event):
they are stored with the answer, in its transaction, on both routes (the save route's one
statement and the checked path FastAPI's route takes), never a second time for a repeat, and
never for an answer that is refused. On SQLite and PostgreSQL (the `client` fixture)."""

from __future__ import annotations

import uuid

import pytest
from helpers.taking_part import HANDED_ON, PLAIN, post_answer, start
from perceptlab.server.store.models import Event, Participant, Response
from sqlalchemy import func, select


def played(index: int, plays: int = 1) -> dict:
    return {
        "kind": "played",
        "trial_index": index,
        "detail": {"plays": plays},
        "client_time": "2026-12-24T10:00:00.000Z",
    }


def answer(index: int, key: str | None = None, value=4, events=None) -> dict:
    return {
        "trial_index": index,
        "value": value,
        "rt_ms": 640.0,
        "plays": 1,
        "idempotency_key": key or uuid.uuid4().hex,
        "events": [played(index)] if events is None else events,
    }


def stored_events(client, token: str) -> list[tuple[int | None, str, dict]]:
    with client.app.state.db.sessions() as session:
        rows = session.execute(
            select(Event.trial_index, Event.kind, Event.detail)
            .join(Participant, Participant.id == Event.participant_id)
            .where(Participant.token == token)
            .order_by(Event.id)
        ).all()
    return [tuple(row) for row in rows]


@pytest.mark.parametrize("headers", [PLAIN, HANDED_ON], ids=["save-route", "fastapi-route"])
def test_an_answers_events_are_stored_with_it_once(client, headers):
    state = start(client)
    token = state["token"]
    # Trial 2's answer carries two events (PostgreSQL's one statement has a row per event).
    carried = {index: [played(index)] for index in range(4)} | {2: [played(2), played(2, 2)]}
    for index in range(4):  # the first by the checked path, the next by the one statement
        key = uuid.uuid4().hex
        reply = post_answer(client, token, answer(index, key, events=carried[index]), headers)
        assert reply.status_code == 200, reply.text
        assert reply.json()["duplicate"] is False
        repeat = post_answer(client, token, answer(index, key), headers)  # a lost reply, sent again
        assert repeat.json()["duplicate"] is True
    events = stored_events(client, token)
    expected = [(e["trial_index"], "played", e["detail"]) for i in range(4) for e in carried[i]]
    assert events == expected


@pytest.mark.parametrize("headers", [PLAIN, HANDED_ON], ids=["save-route", "fastapi-route"])
def test_a_refused_answer_stores_none_of_its_events(client, headers):
    state = start(client)
    token = state["token"]
    assert (
        post_answer(client, token, answer(0), headers).status_code == 200
    )  # the token is known now
    off_scale = post_answer(client, token, answer(1, value=9), headers)
    not_due = post_answer(client, token, answer(3), headers)
    answered = post_answer(client, token, answer(0), headers)  # another key: already answered
    assert (off_scale.status_code, not_due.status_code, answered.status_code) == (422, 409, 409)
    assert stored_events(client, token) == [(0, "played", {"plays": 1})]


def test_an_answer_without_events_stores_none_and_too_many_are_refused(client):
    state = start(client)
    token = state["token"]
    assert post_answer(client, token, answer(0, events=[]), PLAIN).status_code == 200
    many = answer(1, events=[played(1, plays) for plays in range(1, 10)])  # nine
    refused = post_answer(client, token, many, PLAIN)
    assert refused.status_code == 422, refused.text
    assert "events" in refused.text
    with client.app.state.db.sessions() as session:
        assert session.scalar(select(func.count()).select_from(Event)) == 0
        assert session.scalar(select(func.count()).select_from(Response)) == 1
