"""Quotas and cell balance count only sessions that can still finish, on a panel only those with
the panel's id; a quota caps completions. On SQLite and PostgreSQL.

The design (tests/designs/quota-panel.yaml) is a Prolific-style study of three between cells
with a quota of ten: 30 places, as in the reproduction of the issue (30 starts from one address
used to fill it for the whole session timeout).
"""

from __future__ import annotations

import uuid
from collections import Counter

import pytest
from helpers.taking_part import (
    answer_all,
    app_client,
    backdate,
    begin,
    finish,
    participant,
    started,
)
from perceptlab.server.review.dashboard import summary
from perceptlab.server.review.exclusions import screened_data
from perceptlab.server.store.models import Participant
from sqlalchemy import func, select

SLUG = "quota-panel"


@pytest.fixture
def client(database_url, experiments_dir):
    with app_client(database_url, experiments_dir) as test_client:
        yield test_client


def pid() -> str:
    return uuid.uuid4().hex[:24]


def completed_per_cell(client) -> Counter:
    with client.app.state.db.sessions() as session:
        rows = session.scalars(
            select(Participant.between).where(Participant.completed_at.is_not(None))
        )
        return Counter(between["character"] for between in rows)


@pytest.mark.slow
def test_thirty_anonymous_starts_cannot_close_a_panel_study(client):
    refused = [begin(client, SLUG) for _ in range(30)]  # no PROLIFIC_PID
    assert {reply.status_code for reply in refused} == {403}
    detail = refused[0].json()["detail"][0]
    assert detail["loc"] == ["panel", "PROLIFIC_PID"] and detail["type"] == "excluded"
    assert "taken through Prolific" in detail["msg"]
    with client.app.state.db.sessions() as session:
        assert session.scalar(select(func.count()).select_from(Participant)) == 0
    real = started(client, SLUG, prolific=pid())
    assert not real["completed"]
    # 29 more with made-up panel ids hold the other places while they can still finish...
    burst = [started(client, SLUG, prolific=pid()) for _ in range(29)]
    full = begin(client, SLUG, prolific=pid())
    assert full.status_code == 403 and full.json()["detail"][0]["type"] == "closed"
    assert "return your submission on Prolific" in full.json()["detail"][0]["msg"]
    # ...but once quiet for idle_minutes (10) they count no more, and the study is open again.
    for state in burst:
        backdate(client, state, minutes=11)
    assert begin(client, SLUG, prolific=pid()).status_code == 200


@pytest.mark.slow
def test_a_quota_caps_completions(client):
    early = [started(client, SLUG, prolific=pid()) for _ in range(3)]  # one in each cell
    for state in early:
        backdate(client, state, minutes=11)  # quiet: their places are given to others
    others = [started(client, SLUG, prolific=pid()) for _ in range(30)]
    for state in others:
        answer_all(client, state)
        backdate(client, state, minutes=2)  # time enough to have played the clip
        assert finish(client, state).status_code == 200
    assert completed_per_cell(client) == {"SD": 10, "KB": 10, "CP": 10}
    for state in early:  # back, every trial answered, but their cell is full by now
        answer_all(client, state)
        late = finish(client, state)
        assert late.status_code == 403, late.text
        detail = late.json()["detail"][0]
        assert detail["type"] == "closed" and "QU0TA" not in late.text
        assert "filled up while you took part" in detail["msg"]
        assert "return your submission on Prolific" in detail["msg"]
        assert participant(client, state).completed_at is None  # answers kept, not completed
    assert completed_per_cell(client) == {"SD": 10, "KB": 10, "CP": 10}
    assert begin(client, SLUG, prolific=pid()).json()["detail"][0]["type"] == "closed"


def test_in_progress_sessions_count_only_while_they_can_still_finish(client):
    states = [started(client, SLUG, prolific=pid()) for _ in range(30)]
    assert begin(client, SLUG, prolific=pid()).status_code == 403  # 30 live sessions: full
    active, quiet, overdue = states[0], states[1], states[2]
    # Started 11 minutes ago but sent an event just now: still able to finish, still counted.
    backdate(client, active, minutes=11)
    event = {"kind": "visibility_visible"}
    assert client.post(f"/api/participants/{active['token']}/events", json=event).is_success
    assert begin(client, SLUG, prolific=pid()).status_code == 403
    # Quiet for 11 minutes: its place is free.
    backdate(client, quiet, minutes=11)
    newcomer = begin(client, SLUG, prolific=pid())
    assert newcomer.status_code == 200
    assert participant(client, newcomer.json()).between == participant(client, quiet).between
    # Active just now but started 61 minutes ago, past the session timeout (60): not counted.
    backdate(client, overdue, minutes=61)
    assert client.post(f"/api/participants/{overdue['token']}/events", json=event).is_success
    assert begin(client, SLUG, prolific=pid()).status_code == 200
    with client.app.state.db.sessions() as session:
        figures = summary(session, client.app.state.registry, SLUG)
    assert sum(cell.in_progress for cell in figures.cells) == 30
    assert sum(cell.dropped for cell in figures.cells) == 2


def test_a_pilot_needs_no_panel_id_and_takes_no_place(client):
    for _ in range(30):
        started(client, SLUG, prolific=pid())
    assert begin(client, SLUG, prolific=pid()).status_code == 403  # full
    pilot = started(client, SLUG, pilot=True)  # no PROLIFIC_PID: a try-out
    stored = participant(client, pilot)
    assert stored.pilot and stored.client_id.startswith("pilot:")
    answer_all(client, pilot)
    backdate(client, pilot, minutes=2)
    done = finish(client, pilot).json()
    assert done["redirect_url"] is None  # a pilot is not sent to the panel
    assert done["completion_code"] != "QU0TA"  # nor given the panel's code
    with client.app.state.db.sessions() as session:
        figures = summary(session, client.app.state.registry, SLUG)
        left_out = screened_data(session, SLUG).excluded
        with_pilots = screened_data(session, SLUG, include_pilot=True)
    assert figures.pilots == 1 and figures.started == 30 and figures.codes == []
    # Never analysed by default, not even listed as excluded; on demand, judged by the rules
    # like anyone (these answers were sent before their clips had played).
    assert stored.id not in {entry["participant"] for entry in left_out}
    judged = {entry["participant"]: entry["reason"] for entry in with_pilots.excluded}
    assert judged[stored.id] == "rated a clip that had not played to its end"
