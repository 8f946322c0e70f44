"""Catch trials and the exclusion rules: who is left out, and why; nothing is deleted."""

from __future__ import annotations

import uuid

import pytest
from perceptlab.server.review.exclusions import screened_data
from perceptlab.server.store.models import Participant, Response, Trial
from sqlalchemy import func, select

GOOD = {"m1": 6, "m2": 5, "l1": 2, "l2": 3}


def stored_stimuli(client, token: str) -> dict[int, str]:
    with client.app.state.db.sessions() as session:
        rows = session.execute(
            select(Trial.index, Trial.stimulus).join(Participant).where(Participant.token == token)
        )
        return dict(rows.all())


def take_part(client, *, agent, catch=1, rt=800, ratings=GOOD, played=True, finish=True):
    start = client.post(
        "/api/e/quality-test/participants",
        json={"client_id": uuid.uuid4().hex},
        headers={"user-agent": agent},
    ).json()
    stimuli = stored_stimuli(client, start["token"])  # the page itself is never told them
    for trial in start["trials"]:
        stimulus = stimuli[trial["index"]]
        value = catch if stimulus == "press-one" else ratings[stimulus]
        body = {
            "trial_index": trial["index"],
            "value": value,
            "rt_ms": rt,
            "plays": 1,
            "idempotency_key": uuid.uuid4().hex,
        }
        if played:
            body["rating_enabled_at"] = "2026-12-14T10:00:00Z"
        reply = client.post(f"/api/participants/{start['token']}/responses", json=body)
        assert reply.status_code == 200, reply.text
    if finish:
        assert client.post(f"/api/participants/{start['token']}/complete").is_success
    with client.app.state.db.sessions() as session:
        number = session.scalar(select(func.max(Response.participant_id)))
    return number


@pytest.mark.slow
def test_each_rule_excludes_with_its_reason_and_keeps_the_rest(client):
    good = take_part(client, agent="browser-good")
    catch = take_part(client, agent="browser-catch", catch=7)
    fast = take_part(client, agent="browser-fast", rt=90)
    flat = take_part(client, agent="browser-flat", ratings=dict.fromkeys(GOOD, 4))
    twin = take_part(client, agent="browser-good")  # same address and browser as `good`
    unplayed = take_part(client, agent="browser-unplayed", played=False)
    other = take_part(client, agent="browser-other")
    with client.app.state.db.sessions() as session:
        screened = screened_data(session, "quality-test")
        stored = session.scalar(select(func.count()).select_from(Response))
    reasons = {entry["participant"]: entry["reason"] for entry in screened.excluded}
    assert reasons == {
        catch: "failed 1 catch trial(s)",
        fast: "median rt 90 ms is below 200 ms",
        flat: "the same rating on every trial",
        twin: f"same device as participant {good}",
        unplayed: "rated a clip that had not played to its end",
    }
    assert sorted(set(screened.data["participant"])) == [good, other]
    assert len(screened.data) == 2 * 4  # main trials only: no catch, no practice rows
    assert stored == 7 * 5  # every response is still stored


@pytest.mark.slow
def test_a_catch_trial_is_placed_among_the_main_trials_and_exported(client):
    start = client.post("/api/e/quality-test/participants", json={"client_id": "c-1"}).json()
    stimuli = stored_stimuli(client, start["token"])
    assert len(start["trials"]) == 5 and list(stimuli.values()).count("press-one") == 1
    catch_url = next(t["clip_url"] for t in start["trials"] if stimuli[t["index"]] == "press-one")
    assert "catch" not in catch_url  # served under its content hash, like every clip
    assert client.get(catch_url).status_code == 200
