"""The plays of the trial due, as the page reports them (`played` events), in the session's state
on SQLite and PostgreSQL: a reload opens that trial's answer without a second play."""

from __future__ import annotations

from helpers.taking_part import answer, start


def played(client, state: dict, index: int, detail: object) -> None:
    body = {"kind": "played", "trial_index": index, "detail": detail}
    reply = client.post(f"/api/participants/{state['token']}/events", json=body)
    assert reply.status_code == 204, reply.text


def due_plays(client, state: dict) -> int:
    reply = client.get(f"/api/participants/{state['token']}")
    assert reply.status_code == 200, reply.text
    return reply.json()["due_plays"]


def test_the_state_says_how_often_the_due_trials_clips_played(client):
    state = start(client)  # the demo: `replays: false`
    assert due_plays(client, state) == 0
    played(client, state, 0, {"plays": 1})
    played(client, state, 0, {"plays": 1})  # an event sent again after a lost reply
    assert due_plays(client, state) == 1
    assert answer(client, state, 0).status_code == 200
    assert due_plays(client, state) == 0, "trial 1 is due now, and has not played"
    played(client, state, 2, {"plays": 1})  # not the trial due
    assert due_plays(client, state) == 0
    played(client, state, 1, {"plays": 1})
    assert due_plays(client, state) == 1


def test_a_count_out_of_bounds_or_not_a_number_is_not_taken(client):
    state = start(client)
    for detail in ({"plays": "1"}, {"plays": True}, {"plays": -3}, {}):
        played(client, state, 0, detail)
    assert due_plays(client, state) == 0
    played(client, state, 0, {"plays": 50})
    assert due_plays(client, state) == 1, "at most the plays the design allows (no replay)"
