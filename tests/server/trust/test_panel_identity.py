"""Panel ids a stranger cannot bend: each panel's format, one case per panel (an upper-case copy of
a Prolific id is the same person), tombstones for identities that withdrew or were erased, and a
bound on the places one address holds. On SQLite and PostgreSQL."""

from __future__ import annotations

import uuid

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
from perceptlab.server.store.models import Erasure, Participant, Tombstone
from sqlalchemy import func, select


@pytest.fixture
def client(database_url, experiments_dir):
    with app_client(database_url, experiments_dir) as test_client:
        yield test_client


def pid() -> str:
    return uuid.uuid4().hex[:24]


def rows(client, model) -> list:
    with client.app.state.db.sessions() as session:
        return list(session.scalars(select(model)))


def people(client) -> int:
    with client.app.state.db.sessions() as session:
        return session.scalar(select(func.count()).select_from(Participant))


def detail(reply) -> dict:
    return reply.json()["detail"][0]


def test_each_panel_takes_only_ids_of_its_format_and_says_which(client):
    for made_up in ("p3", "someone", "5f0c" + "0" * 19, "5f0c" + "g" * 20, "5f0c" + "0" * 21):
        refused = begin(client, "prolific-test", prolific=made_up)
        assert refused.status_code == 422, made_up
        assert detail(refused)["loc"] == ["panel", "PROLIFIC_PID"]
        assert "not a valid Prolific id (24 hexadecimal digits)" in detail(refused)["msg"]
    for made_up in ("W42", "a", "A", "A1-2", "A" + "1" * 64):
        refused = begin(client, "mturk-test", workerId=made_up, assignmentId="A7")
        assert refused.status_code == 422, made_up
        assert detail(refused)["loc"] == ["panel", "workerId"]
    assert begin(client, "custom-test", pid="member 42").status_code == 422
    assert people(client) == 0
    worker = started(client, "mturk-test", workerId="a2x9k3", assignmentId="A7")
    assert participant(client, worker).client_id == "mturk:A2X9K3"  # MTurk's ids: capitals
    member = started(client, "custom-test", pid="Member.42@panel")  # kept as it came
    assert participant(client, member).client_id == "custom:Member.42@panel"


def test_an_upper_case_copy_of_a_prolific_id_is_the_same_person(client):
    person, secret = pid(), "the-secret-of-the-first-browser-1"
    state = started(client, "prolific-test", prolific=person, secret=secret, STUDY_ID="st1")
    stored = participant(client, state)
    assert stored.client_id == f"prolific:{person}" and stored.panel["PROLIFIC_PID"] == person
    copy = begin(client, "prolific-test", prolific=person.upper(), STUDY_ID="st1")
    assert copy.status_code == 403 and detail(copy)["loc"] == ["resume_secret"]
    assert state["token"] not in copy.text and people(client) == 1
    # The person's own browser resumes under either case: one session, one place.
    again = started(client, "prolific-test", prolific=person.upper(), secret=secret)
    assert again["token"] == state["token"] and people(client) == 1
    # An upper-case id that is new is stored in lower case (as Prolific lists it).
    other = pid()
    fresh = started(client, "prolific-test", prolific=other.upper())
    assert participant(client, fresh).panel["PROLIFIC_PID"] == other


def test_a_withdrawn_and_erased_panel_id_cannot_start_again(client):
    person, secret = pid(), "the-secret-of-the-first-browser-2"
    state = started(client, "prolific-test", prolific=person, secret=secret)  # withdrawal: delete
    gone = client.post(f"/api/participants/{state['token']}/withdraw")
    assert gone.status_code == 200 and gone.json()["deleted"] is True
    assert people(client) == 0 and len(rows(client, Erasure)) == 1
    for attempt in ({"secret": secret}, {}, {"browser": "another-browser"}):
        for sent in (person, person.upper()):
            refused = begin(client, "prolific-test", prolific=sent, **attempt)
            assert refused.status_code == 403, (sent, attempt)
            assert detail(refused)["type"] == "excluded"
            assert detail(refused)["msg"].startswith("you withdrew from this study")
    assert people(client) == 0
    # What is kept says nothing of the person: a keyed hash, the study, why and when.
    [stone] = rows(client, Tombstone)
    assert (stone.experiment, stone.reason) == ("prolific-test", "withdrawn")
    assert person not in stone.key and person.upper() not in stone.key
    assert len(stone.key) == 64
    # Another study, and another person, are not affected; a pilot may try again.
    assert begin(client, "mturk-test", workerId="A" + person[:10].upper()).status_code == 200
    assert begin(client, "prolific-test", prolific=pid()).status_code == 200
    pilot = started(client, "prolific-test", pilot=True, browser="pilot-browser")
    client.post(f"/api/participants/{pilot['token']}/withdraw")
    assert begin(client, "prolific-test", pilot=True, browser="pilot-browser").status_code == 200


def test_an_erasure_on_request_leaves_a_tombstone_too(client, monkeypatch, capsys):
    person = pid()
    started(client, "prolific-test", prolific=person)
    from perceptlab.server.cli import main
    from perceptlab.server.config import get_settings

    monkeypatch.setenv("DATABASE_URL", str(client.app.state.settings.database_url))
    get_settings.cache_clear()
    assert main(["delete", "prolific-test", "--participant", person]) == 0
    assert people(client) == 0
    assert [stone.reason for stone in rows(client, Tombstone)] == ["request"]
    refused = begin(client, "prolific-test", prolific=person)
    assert refused.status_code == 403 and detail(refused)["type"] == "excluded"


@pytest.fixture
def unexempt(database_url, experiments_dir):
    """The app with the test client's address counted like anyone's."""
    with app_client(database_url, experiments_dir) as test_client:
        test_client.app.state.settings.rate_limit_exempt = []
        yield test_client


def test_one_address_holds_at_most_three_unverified_places_of_a_quota(unexempt):
    client = unexempt
    held = [started(client, "quota-panel", prolific=pid()) for _ in range(3)]
    for _ in range(5):  # made-up ids of the right format, from the same address
        refused = begin(client, "quota-panel", prolific=pid())
        assert refused.status_code == 429, refused.text
        assert "3 sessions of this study are already under way or done" in detail(refused)["msg"]
        assert refused.headers["retry-after"] == "60"
    assert people(client) == 3
    # A place given back (the session went quiet for idle_minutes) can be taken again...
    backdate(client, held[0], minutes=11)
    assert begin(client, "quota-panel", prolific=pid()).status_code == 200
    # ...and a completed session keeps its place, as the quota counts it.
    answer_all(client, held[1])
    backdate(client, held[1], minutes=2)
    assert finish(client, held[1]).status_code == 200
    assert begin(client, "quota-panel", prolific=pid()).status_code == 429
    # A study without a quota leaves the address free (a place there keeps no one out).
    for _ in range(5):
        assert begin(client, "prolific-test", prolific=pid()).status_code == 200
