"""The fast save path (one statement for a participant the server has seen) on SQLite and
PostgreSQL: it stores only what the checked path would, refuses the same way, and is one
statement."""

from __future__ import annotations

import pytest
from helpers.taking_part import answer, count, start
from perceptlab.server.store.models import Participant, Response, utcnow
from sqlalchemy import event, update


def known_participant(client):
    """A started participant with trial 0 answered, so the server knows its token."""
    state = start(client)
    reply = answer(client, state, 0)
    assert reply.status_code == 200, reply.text
    return state


def test_a_known_participants_answer_is_one_statement(client, settings):
    state = known_participant(client)
    engine = client.app.state.db.engine
    statements: list[str] = []

    def record(_conn, _cursor, statement, *_args):
        statements.append(statement)

    event.listen(engine, "before_cursor_execute", record)
    try:
        reply = answer(client, state, 1, value=5)
    finally:
        event.remove(engine, "before_cursor_execute", record)
    assert reply.status_code == 200, reply.text
    assert reply.json()["duplicate"] is False and reply.json()["next_index"] == 2
    assert len(statements) == 1, statements
    assert statements[0].lstrip().upper().startswith("INSERT INTO RESPONSES")
    assert count(settings, Response) == 2


@pytest.mark.parametrize(
    ("change", "field", "status"),
    [
        ({"value": 8}, "value", 422),  # off the demo's 7-point scale
        ({"value": 3.5}, "value", 422),  # a Likert answer is an integer
        ({"plays": 2}, "plays", 422),  # the demo allows no replays
        ({"trial_index": 0}, "trial_index", 409),  # answered already, under another key
        ({"trial_index": 5}, "trial_index", 409),  # not the trial that is due
        ({"trial_index": 99}, "trial_index", 404),
    ],
)
def test_a_known_participants_bad_answer_is_refused_and_stores_nothing(
    client, settings, change, field, status
):
    state = known_participant(client)
    body = {"trial_index": 1, "value": 4, "rt_ms": 500, "plays": 1, "idempotency_key": "k" * 16}
    body.update(change)
    reply = client.post(f"/api/participants/{state['token']}/responses", json=body)
    assert reply.status_code == status, reply.text
    assert field in reply.json()["detail"][0]["loc"]
    assert count(settings, Response) == 1


def test_a_known_participants_repeat_returns_the_stored_row(client, settings):
    state = known_participant(client)
    first = answer(client, state, 1, value=6, key="fast-retry-0001")
    repeat = answer(client, state, 1, value=6, key="fast-retry-0001")
    assert first.status_code == repeat.status_code == 200, repeat.text
    assert (first.json()["duplicate"], repeat.json()["duplicate"]) == (False, True)
    assert repeat.json()["received_at"] == first.json()["received_at"]
    assert repeat.json()["next_index"] == first.json()["next_index"] == 2
    assert count(settings, Response) == 2


def test_a_completed_session_takes_no_answer_even_when_known(client, settings):
    state = known_participant(client)
    # Mark it completed behind the server's back, as another instance would have.
    with client.app.state.db.sessions() as session:
        session.execute(
            update(Participant)
            .where(Participant.token == state["token"])
            .values(completed_at=utcnow())
        )
        session.commit()
    reply = answer(client, state, 1)
    assert reply.status_code == 409, reply.text
    assert "completed" in reply.json()["detail"][0]["msg"]
    assert count(settings, Response) == 1


def test_a_withdrawn_session_takes_no_answer_and_cannot_complete(client, settings):
    state = known_participant(client)
    # Withdrawn under `withdrawal: keep` (its rows stay), e.g. through another instance.
    with client.app.state.db.sessions() as session:
        session.execute(
            update(Participant)
            .where(Participant.token == state["token"])
            .values(withdrawn_at=utcnow())
        )
        session.commit()
    reply = answer(client, state, 1)
    assert reply.status_code == 409, reply.text
    assert "withdrew" in reply.json()["detail"][0]["msg"]
    assert count(settings, Response) == 1
    done = client.post(f"/api/participants/{state['token']}/complete")
    assert done.status_code == 409, done.text
    assert "withdrew" in done.json()["detail"][0]["msg"]
