"""Per-token limits on SQLite and PostgreSQL: a flood of events, heartbeats or reads from one
token is refused with 429 and Retry-After once past its bucket, stores nothing more, and costs
no database work while refused; answers are never refused; the bucket is shared by every
process on the database; other tokens are untouched."""

from __future__ import annotations

import uuid

import pytest
from fastapi.testclient import TestClient
from helpers.taking_part import answer, app_client, count, start
from perceptlab.server.store.db import make_engine, make_sessionmaker
from perceptlab.server.store.models import Event, Response
from perceptlab.server.trust.limits import take
from perceptlab.server.trust.token_limits import LEASE, LIMITS
from sqlalchemy import event

EVENTS = LIMITS["events"].burst
BEATS = LIMITS["heartbeats"].burst
READS = LIMITS["reads"].burst


def frozen(client: TestClient, at: float = 1_000_000.0) -> TestClient:
    """The app's limits on a clock that stands still: no bucket refills and no refusal lapses
    while the test runs, however slow the machine is; and no hold before a refusal."""
    limits = client.app.state.token_limits
    limits.clock = limits.refused.clock = lambda: at
    limits.hold_s = (
        0.0  # refusals from memory answered at once (a flood's pace is bench/flood.py's)
    )
    return client


@pytest.fixture
def api(database_url, experiments_dir):
    with app_client(database_url, experiments_dir) as client:
        yield frozen(client)


def send_event(client: TestClient, token: str, n: int = 0):
    body = {"kind": "focus_lost", "detail": {"n": n}, "trial_index": None}
    return client.post(f"/api/participants/{token}/events", json=body)


def statements_during(client: TestClient):
    """A list that collects every SQL statement the app's engine runs from now on."""
    seen: list[str] = []
    engine = client.app.state.db.engine
    event.listen(engine, "before_cursor_execute", lambda *a: seen.append(a[2]))
    return seen


def test_an_event_flood_from_one_token_is_refused_and_stores_nothing_more(api, database_url):
    flooder, other = start(api), start(api)
    codes = [send_event(api, flooder["token"], n).status_code for n in range(EVENTS + 40)]
    assert codes == [204] * EVENTS + [429] * 40
    refused = send_event(api, flooder["token"])
    assert refused.status_code == 429
    assert refused.json()["detail"][0]["type"] == "rate_limited"
    assert refused.json()["detail"][0]["loc"] == ["token"]
    per_s = LIMITS["events"].per_minute / 60
    assert 1 <= int(refused.headers["retry-after"]) <= int(1 / per_s) + 1
    assert refused.headers["x-content-type-options"] == "nosniff"  # the security headers too
    settings = api.app.state.settings
    assert count(settings, Event) == EVENTS

    # While refused, the same call is answered from memory: it sends the database nothing (no
    # lookup of the token, no bucket, no event; the app's own timers may query meanwhile).
    seen = statements_during(api)
    assert all(send_event(api, flooder["token"]).status_code == 429 for _ in range(50))
    ours = [
        sql
        for sql in seen
        if any(t in sql for t in ("participants.token", "start_limits", "events"))
    ]
    assert ours == []

    # Its answers are still taken, and another token's events are not limited by it.
    assert answer(api, flooder, 0).status_code == 200
    assert count(settings, Response) == 1
    assert send_event(api, other["token"]).status_code == 204
    beat = api.post(f"/api/participants/{flooder['token']}/heartbeat")
    assert beat.status_code == 204  # another kind of call has its own bucket


def test_heartbeats_and_reads_are_limited_per_token(api):
    state = start(api)
    token = state["token"]
    beats = [api.post(f"/api/participants/{token}/heartbeat").status_code for _ in range(BEATS + 5)]
    assert beats == [204] * BEATS + [429] * 5
    reads = [api.get(f"/api/participants/{token}").status_code for _ in range(READS)]
    assert reads == [200] * READS
    for path in ("", "/config", "/answers"):  # the reads share one bucket
        refused = api.get(f"/api/participants/{token}{path}")
        assert refused.status_code == 429 and int(refused.headers["retry-after"]) >= 1
    assert all(answer(api, state, i).status_code == 200 for i in range(3))


def test_answers_are_never_limited(api):
    """An answer (and its replay by the outbox) is taken however many calls the token makes."""
    state = start(api)
    for i in range(EVENTS + 1):
        send_event(api, state["token"], i)
    replies = [answer(api, state, i % 20, key=f"answer-key-{i % 20}") for i in range(3 * READS)]
    assert {reply.status_code for reply in replies} == {200}


def test_a_made_up_token_is_not_found_and_remembered_nowhere(api):
    made_up = uuid.uuid4().hex
    codes = {send_event(api, made_up).status_code for _ in range(EVENTS + 10)}
    assert codes == {404}
    assert len(api.app.state.token_limits.refused) == 0


def test_the_limit_is_shared_by_every_process_on_the_database(database_url, experiments_dir):
    """Two apps on one database stand for two workers (or two instances): the calls they take
    from one token together stay within its bucket, up to the lease the other still holds."""
    with (
        app_client(database_url, experiments_dir) as one,
        app_client(database_url, experiments_dir) as two,
    ):
        frozen(one), frozen(two)
        token = start(one)["token"]
        codes = [
            send_event(client, token, n).status_code for n in range(EVENTS) for client in (one, two)
        ]
        accepted = codes.count(204)
        assert EVENTS <= accepted <= EVENTS + LEASE - 1
        assert codes[-1] == 429
        assert count(one.app.state.settings, Event) == accepted


def test_a_bucket_gives_leases_then_waits_for_its_refill(database_url):
    with make_sessionmaker(make_engine(database_url))() as session:
        takes = [take(session, "c:test:1", 60, 12, want=5, now=0.0) for _ in range(4)]
        assert takes == [(5, 0.0), (5, 0.0), (2, 0.0), (0, pytest.approx(1.0))]
        assert take(session, "c:test:1", 60, 12, want=5, now=0.25) == (0, pytest.approx(0.75))
        assert take(session, "c:test:1", 60, 12, want=5, now=3.5) == (3, 0.0)
        assert take(session, "c:test:2", 60, 12, want=5, now=3.5) == (5, 0.0)
