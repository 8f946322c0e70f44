"""The participant API on SQLite and PostgreSQL: start, resume, respond, refuse, complete."""

from __future__ import annotations

import pytest
from helpers.taking_part import answer, count, start
from perceptlab.server.data.export import export_rows
from perceptlab.server.design.schedule import schedule
from perceptlab.server.store.db import make_engine, make_sessionmaker
from perceptlab.server.store.models import Event, Participant, Response, Trial
from sqlalchemy import select


@pytest.mark.slow
def test_start_gives_the_scheduled_trials_without_revealing_conditions(client, settings):
    state = start(client)
    assert len(state["trials"]) == 20  # 2 practice + 3 profiles x 2 durations x 3 exemplars
    assert [t["practice"] for t in state["trials"]].count(True) == 2
    assert state["next_index"] == 0 and state["answered"] == [] and not state["completed"]
    public = {"index", "block", "practice", "clip_url", "clip_urls"}
    assert all(set(t) == public and t["clip_urls"] is None for t in state["trials"])
    clip = client.get(state["trials"][0]["clip_url"])
    assert clip.status_code == 200 and clip.content[4:8] == b"ftyp"  # a real MP4 file
    assert count(settings, Trial) == 20


def test_the_stored_trials_follow_the_seeded_schedule(client, settings):
    state = start(client)
    with make_sessionmaker(make_engine(settings.database_url))() as session:
        participant = session.scalar(select(Participant).where(Participant.token == state["token"]))
        stored = session.scalars(
            select(Trial.stimulus)
            .where(Trial.participant_id == participant.id)
            .order_by(Trial.index)
        ).all()
    design = client.app.state.registry.get("demo").design
    assert stored == [t.stimulus for t in schedule(design, participant.seed)]


@pytest.mark.slow
def test_the_same_client_resumes_with_its_secret_and_never_gets_a_second_participant(
    client, settings
):
    secret = "s" * 32
    first = start(client, client_id="browser-123456", secret=secret)
    assert first["resume_secret"] is None  # the browser made it, so it is not sent back
    assert answer(client, first, 0).status_code == 200
    again = start(client, client_id="browser-123456", secret=secret)
    assert again["token"] == first["token"]
    assert again["answered"] == [0] and again["next_index"] == 1
    for wrong in ({}, {"resume_secret": "x" * 32}):  # the id alone resumes nothing
        reply = client.post(
            "/api/e/demo/participants", json={"client_id": "browser-123456", **wrong}
        )
        assert reply.status_code == 403 and first["token"] not in reply.text
        assert reply.json()["detail"][0]["loc"] == ["resume_secret"]
    assert count(settings, Participant) == 1


def test_a_repeated_submit_returns_the_stored_response_and_stores_one_row(client, settings):
    state = start(client)
    first = answer(client, state, 0, value=6, key="retry-key-0001")
    repeat = answer(client, state, 0, value=6, key="retry-key-0001")
    assert first.status_code == repeat.status_code == 200
    assert repeat.json()["duplicate"] is True and first.json()["duplicate"] is False
    assert repeat.json()["received_at"] == first.json()["received_at"]
    other = answer(client, state, 0, value=2, key="another-key-01")
    assert other.status_code == 409 and other.json()["detail"][0]["loc"] == ["trial_index"]
    assert count(settings, Response) == 1


@pytest.mark.parametrize(
    ("change", "field", "status"),
    [
        ({"value": 8}, "value", 422),  # off a 7-point scale
        ({"value": 3.5}, "value", 422),  # a Likert answer is an integer
        ({"value": 0}, "value", 422),
        ({"plays": 2}, "plays", 422),  # the demo allows no replays
        ({"plays": 0}, "plays", 422),  # rated without the clip having played
        ({"rt_ms": -1}, "rt_ms", 422),
        ({"trial_index": 5}, "trial_index", 409),  # not the trial that is due
        ({"trial_index": 99}, "trial_index", 404),
        ({"colour": "red"}, "colour", 422),  # unknown field
    ],
)
def test_a_bad_response_is_refused_in_json_naming_the_field_and_stores_nothing(
    client, settings, change, field, status
):
    state = start(client)
    body = {"trial_index": 0, "value": 4, "rt_ms": 500, "plays": 1, "idempotency_key": "k" * 16}
    body.update(change)
    reply = client.post(f"/api/participants/{state['token']}/responses", json=body)
    assert reply.status_code == status, reply.text
    assert field in reply.json()["detail"][0]["loc"]
    assert reply.json()["detail"][0]["msg"]
    assert count(settings, Response) == 0


@pytest.mark.slow
def test_unknown_token_and_unknown_experiment_are_404_json(client):
    reply = client.get("/api/participants/" + "x" * 43)
    assert reply.status_code == 404 and reply.json()["detail"][0]["loc"] == ["token"]
    reply = client.post("/api/e/nope/participants", json={"client_id": "abcdefgh12"})
    assert reply.status_code == 404 and reply.json()["detail"][0]["loc"] == ["slug"]


def test_an_oversized_body_is_refused_with_413(client, settings):
    state = start(client)
    reply = client.post(
        f"/api/participants/{state['token']}/events",
        content=b'{"kind": "x", "detail": {"a": "' + b"y" * 70_000 + b'"}}',
        headers={"content-type": "application/json"},
    )
    assert reply.status_code == 413 and reply.json()["detail"][0]["type"] == "too_large"
    assert count(settings, Event) == 0


@pytest.mark.slow
def test_a_chunked_oversized_body_is_refused_too(client, settings):
    state = start(client)

    def chunks():  # no Content-Length: the limit must count the bytes as they come
        yield b'{"kind": "x", "detail": {"a": "'
        for _ in range(70):
            yield b"y" * 1000
        yield b'"}}'

    reply = client.post(
        f"/api/participants/{state['token']}/events",
        content=chunks(),
        headers={"content-type": "application/json"},
    )
    assert reply.status_code == 413 and reply.json()["detail"][0]["type"] == "too_large"
    assert count(settings, Event) == 0


@pytest.mark.slow
def test_completion_needs_every_trial_then_gives_the_code_and_exports_tidy_rows(client, settings):
    state = start(client)
    early = client.post(f"/api/participants/{state['token']}/complete")
    assert early.status_code == 409 and "20 trial(s)" in early.json()["detail"][0]["msg"]
    for trial in state["trials"]:
        reply = answer(client, state, trial["index"], value=1 + trial["index"] % 7)
        assert reply.status_code == 200, reply.text
    done = client.post(f"/api/participants/{state['token']}/complete")
    assert done.status_code == 200 and done.json()["completion_code"] == "DEMO2026"
    assert start(client, client_id=None)["token"] != state["token"]
    resumed = client.get(f"/api/participants/{state['token']}").json()
    assert resumed["completed"] and resumed["completion_code"] == "DEMO2026"
    with make_sessionmaker(make_engine(settings.database_url))() as session:
        columns, rows = export_rows(session, "demo")
    assert columns[:8] == [
        "experiment",
        "version",
        "participant",
        "client_id",
        "trial",
        "block",
        "practice",
        "stimulus",
    ]
    assert {"profile", "duration", "response", "rt_ms", "plays", "received_at"} <= set(columns)
    assert [row["response"] for row in rows] == [1 + i % 7 for i in range(20)]
    assert all(row["profile"] in {"model", "linear", "ease"} for row in rows if not row["practice"])
    assert rows[0]["shown_at"] == "2026-12-14T10:00:00.000Z" and rows[0]["rt_ms"] == 812.5


@pytest.mark.slow
def test_between_levels_are_assigned_to_the_least_filled_cell(client):
    groups = []
    for _ in range(4):
        state = start(client, slug="slider-test")
        token = state["token"]
        participant_levels = client.app.state.db.sessions().scalar(
            select(Participant.between).where(Participant.token == token)
        )
        groups.append(participant_levels["group"])
        assert len(state["trials"]) == 4  # one group's two clips, in two blocks
    assert sorted(groups) == ["a", "a", "b", "b"]


@pytest.mark.slow
def test_events_are_stored(client, settings):
    state = start(client)
    reply = client.post(
        f"/api/participants/{state['token']}/events",
        json={"kind": "focus_lost", "trial_index": 3, "detail": {"hidden": True}},
    )
    assert reply.status_code == 204
    bad = client.post(f"/api/participants/{state['token']}/events", json={"kind": "Bad Kind!"})
    assert bad.status_code == 422 and bad.json()["detail"][0]["loc"] == ["body", "kind"]
    assert count(settings, Event) == 1


@pytest.mark.slow
def test_a_slider_value_must_lie_within_its_range(client):
    state = start(client, slug="slider-test")
    assert answer(client, state, 0, value=100.5).status_code == 422
    assert answer(client, state, 0, value=73.0, plays=3).status_code == 200  # replays allowed
    assert answer(client, state, 1, value=50, plays=4).status_code == 422  # max_plays is 3


@pytest.mark.slow
def test_clips_can_come_from_a_configured_base_url(settings):
    from fastapi.testclient import TestClient
    from perceptlab.server.http.app import create_app

    settings = settings.model_copy(update={"clip_base_url": "https://cdn.example.org/clips/"})
    with TestClient(create_app(settings)) as cdn_client:
        state = start(cdn_client)
    assert state["trials"][0]["clip_url"].startswith("https://cdn.example.org/clips/demo/")
    assert state["trials"][0]["clip_url"].endswith(".mp4")
