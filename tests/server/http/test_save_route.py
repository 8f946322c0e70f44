"""The save's own route (`http/save_route.py`) answers as the FastAPI route it stands in front
of: the same reply for a stored answer, a repeat and every refusal. A request the route hands
on (here: a content type with a charset) is answered by the FastAPI route itself, so each case
is sent both ways and the answers compared."""

from __future__ import annotations

import json
import re
import uuid

import pytest
from helpers.taking_part import count, start
from perceptlab.server.http.save_route import SaveRoute
from perceptlab.server.store.models import Event, Response
from sqlalchemy import select

PLAIN = {"content-type": "application/json"}  # taken by the save route
HANDED_ON = {"content-type": "application/json; charset=utf-8"}  # answered by FastAPI's route
MOMENT = re.compile(r"^\d{4}-\d\d-\d\dT\d\d:\d\d:\d\d(\.\d+)?(Z|[+-]\d\d:\d\d)$")


def body(index: int, key: str | None = None, **change) -> dict:
    sent = {
        "trial_index": index,
        "value": 4,
        "rt_ms": 812.5,
        "plays": 1,
        "idempotency_key": key or uuid.uuid4().hex,
        "shown_at": "2026-12-14T10:00:00.000Z",
    }
    sent.update(change)
    return sent


def post(client, token: str, sent, headers: dict):
    content = sent if isinstance(sent, bytes) else json.dumps(sent).encode()
    return client.post(f"/api/participants/{token}/responses", content=content, headers=headers)


def same_reply(ours, theirs) -> None:
    assert ours.status_code == theirs.status_code, (ours.text, theirs.text)
    assert ours.headers["content-type"] == theirs.headers["content-type"]
    if ours.status_code == 200:
        a, b = ours.json(), theirs.json()
        assert MOMENT.match(a.pop("received_at")) and MOMENT.match(b.pop("received_at"))
        assert a == b
    else:
        assert ours.json() == theirs.json()


def test_the_save_route_is_routed_first(client):
    assert isinstance(client.app.router.routes[0], SaveRoute)


def test_a_stored_answer_and_its_repeat_are_answered_alike_either_way(client, settings):
    ours, theirs = start(client)["token"], start(client)["token"]
    for index in range(3):  # the first is the checked path, the others the one-statement one
        key_a, key_b = uuid.uuid4().hex, uuid.uuid4().hex
        stored = post(client, ours, body(index, key_a), PLAIN)
        assert stored.status_code == 200 and stored.json()["next_index"] == index + 1
        same_reply(stored, post(client, theirs, body(index, key_b), HANDED_ON))
        repeat = post(client, ours, body(index, key_a), PLAIN)
        assert repeat.json()["duplicate"] is True
        same_reply(repeat, post(client, theirs, body(index, key_b), HANDED_ON))
    assert count(settings, Response) == 6


@pytest.mark.parametrize(
    "sent",
    [
        body(1, value=8),  # off the demo's 7-point scale: the design's refusal
        body(1, value="4"),  # not a number: the schema's 422
        body(5),  # not due
        body(99),  # no such trial
        {"trial_index": 1},  # fields missing
        [1, 2],  # not an object
        b"{not json",
        b"",
    ],
)
def test_a_refusal_is_the_same_either_way(client, settings, sent):
    token = start(client)["token"]
    assert post(client, token, body(0), PLAIN).status_code == 200
    same_reply(post(client, token, sent, PLAIN), post(client, token, sent, HANDED_ON))
    assert count(settings, Response) == 1


def test_an_unknown_or_malformed_token_is_refused_the_same_either_way(client):
    for token in ("x" * 30, "short", "y" * 65):
        same_reply(post(client, token, body(0), PLAIN), post(client, token, body(0), HANDED_ON))


def test_an_event_is_answered_alike_either_way_and_stored_once(client):
    token = start(client)["token"]
    api = f"/api/participants/{token}/events"
    sent = json.dumps({"kind": "played", "detail": {"plays": 1}, "trial_index": 0}).encode()
    first = client.post(api, content=sent, headers=PLAIN)  # the token is not known yet
    replies = [client.post(api, content=sent, headers=PLAIN) for _ in range(8)]
    handed_on = client.post(api, content=sent, headers=HANDED_ON)
    for reply in [first, *replies]:
        assert reply.status_code == handed_on.status_code == 204
        assert reply.content == handed_on.content == b""
        assert reply.headers.get("content-type") == handed_on.headers.get("content-type")
        assert reply.headers.get("content-length") == handed_on.headers.get("content-length")
    with client.app.state.db.sessions() as session:
        stored = session.scalars(select(Event.kind).where(Event.trial_index == 0)).all()
    assert stored == ["played"] * 10


@pytest.mark.parametrize("sent", [{"kind": "Bad Kind!"}, {"kind": "played", "trial_index": -1}])
def test_a_refused_event_is_refused_the_same_either_way(client, sent):
    token = start(client)["token"]
    api = f"/api/participants/{token}/events"
    assert client.post(api, json={"kind": "played"}).status_code == 204  # now known
    ours = client.post(api, content=json.dumps(sent).encode(), headers=PLAIN)
    same_reply(ours, client.post(api, content=json.dumps(sent).encode(), headers=HANDED_ON))
    assert ours.status_code == 422
