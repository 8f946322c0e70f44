"""Junk sessions held back from their completion code by the design's `quality:` rules (a
Prolific design, tests/designs/quality-panel.yaml): they complete, but get no code and no
redirect, the page's state shows none either, and `perceptlab codes` and the dashboard say
why, until the experimenter approves the session. An honest session gets its code. On SQLite
and PostgreSQL."""

from __future__ import annotations

import asyncio
import json
import uuid

import pytest
from helpers.prolific_fake import TOKEN as PROLIFIC_TOKEN
from helpers.prolific_fake import FakeProlific
from helpers.servers import LiveServer
from helpers.taking_part import (
    answer_all,
    app_client,
    backdate,
    begin,
    finish,
    participant,
    started,
)
from perceptlab.server.cli import main
from perceptlab.server.config import get_settings
from perceptlab.server.data.codes import completion_codes
from perceptlab.server.data.export import export_rows
from perceptlab.server.data.export_tables import participants_table
from perceptlab.server.design.loading import DesignError, load_design
from perceptlab.server.planning.bots import simulate
from perceptlab.server.review.decisions import decide
from perceptlab.server.store.models import Trial, utcnow
from perceptlab.server.trust.quality import MIN_FRACTION
from sqlalchemy import select

TOKEN = "t0ken-for-the-quality-tests"
SLUG = "quality-panel"
CODE = "QU4L1TY"
VARIED = [2, 5, 3, 6]  # the four main trials' answers of someone who looks


@pytest.fixture
def client(database_url, experiments_dir):
    with app_client(database_url, experiments_dir, admin_token=TOKEN) as test_client:
        yield test_client


def pid() -> str:
    return uuid.uuid4().hex[:24]


def catch_index(client, state: dict) -> int:
    """Which trial is the catch trial (the participant's page cannot tell; the test can)."""
    stored = participant(client, state)
    with client.app.state.db.sessions() as session:
        return session.scalar(
            select(Trial.index).where(Trial.participant_id == stored.id, Trial.catch.is_(True))
        )


def take_part(client, state: dict, *, values=VARIED, rt_ms: float = 900, catch: int = 1) -> None:
    """Answer every trial: the main ones with `values` in turn, the catch trial with `catch`."""
    caught = catch_index(client, state)
    main = iter(values)
    for trial in state["trials"]:
        value = catch if trial["index"] == caught else next(main)
        body = {
            "trial_index": trial["index"],
            "value": value,
            "rt_ms": rt_ms,
            "plays": 1,
            "idempotency_key": uuid.uuid4().hex,
            "rating_enabled_at": "2026-12-14T10:00:00Z",  # played to its end, as the page says
        }
        reply = client.post(f"/api/participants/{state['token']}/responses", json=body)
        assert reply.status_code == 200, reply.text


def admin() -> dict[str, str]:
    return {"Authorization": f"Bearer {TOKEN}"}


def listed(client) -> dict[int, dict]:
    """`perceptlab codes`' rows (the dashboard shows the same) by participant number."""
    with client.app.state.db.sessions() as session:
        _, rows = completion_codes(session, SLUG)
    return {row["participant"]: row for row in rows}


def state_code(client, state: dict) -> str | None:
    return client.get(f"/api/participants/{state['token']}").json()["completion_code"]


def test_an_honest_session_gets_its_code_and_the_redirect(client):
    state = started(client, SLUG, prolific=pid())
    take_part(client, state)
    backdate(client, state, minutes=1)
    done = finish(client, state).json()
    assert done["completion_code"] == CODE and done["held"] is False
    assert done["redirect_url"].endswith(f"cc={CODE}")
    row = listed(client)[participant(client, state).id]
    assert row["completion_code"] == CODE and row["flags"] == ""


@pytest.mark.parametrize(
    ("answers", "reason"),
    [
        ({"rt_ms": 0}, "4 of 4 answers faster than 150 ms"),
        ({"values": [4, 4, 4, 4]}, "the same answer on all 4 trials"),
        ({"catch": 6}, "failed 1 catch trial(s)"),
    ],
    ids=["rt-zero", "one-rating-throughout", "catch-failed"],
)
def test_a_junk_session_completes_but_gets_no_code_nor_redirect(client, answers, reason):
    state = started(client, SLUG, prolific=pid())
    take_part(client, state, **answers)
    backdate(client, state, minutes=1)  # long enough: only the answers give it away
    reply = finish(client, state)
    assert reply.status_code == 200
    done = reply.json()
    assert done["held"] is True and done["completion_code"] is None
    assert done["redirect_url"] is None and done["submit_url"] is None
    assert CODE not in reply.text
    assert participant(client, state).completed_at is not None  # completed and kept
    assert state_code(client, state) is None  # a reload shows no code either
    assert CODE not in finish(client, state).text  # nor does completing again
    row = listed(client)[participant(client, state).id]
    assert row["completion_code"] == "" and row["flags"] == f"code held back: {reason}"
    dashboard = client.get(f"/admin/e/{SLUG}", headers=admin()).json()
    assert [r["flags"] for r in dashboard["codes"]] == [f"code held back: {reason}"]
    with client.app.state.db.sessions() as session:  # the exports say so too
        _, rows = export_rows(session, SLUG)
        people = participants_table(session, SLUG).rows
    assert {row["held_reason"] for row in rows} == {reason}
    assert [person["held_reason"] for person in people] == [reason]


def test_a_session_as_long_as_its_clips_without_time_to_answer_is_held(client):
    """The issue's fakes: done right after the clips' playing time, so the panel's refusal
    (90 % of that time) lets them complete; answering takes time too."""
    state = started(client, SLUG, prolific=pid())
    take_part(client, state)
    stored = participant(client, state)
    seconds = stored.min_seconds
    assert seconds and seconds > 1  # five real clips
    # Just past the panel's refusal (90 % of the clips' time), so the answers' 300 ms each is
    # what holds it; the wall time until `finish` counts too and must not release the code, so
    # the session is placed at the window's start, not at the clips' full time (which left only
    # a 0.1 x clips + 300 ms x answers margin, spent by a loaded machine).
    answers = len(state["trials"])
    window = answers * 0.3
    elapsed = (utcnow() - stored.started_at).total_seconds()
    target = MIN_FRACTION * seconds + 0.1
    assert window > 1.0  # the room left for the one request below
    backdate(client, state, minutes=(target - elapsed) / 60)
    done = finish(client, state).json()
    assert done["held"] is True and done["completion_code"] is None
    [row] = listed(client).values()
    assert row["flags"].startswith("code held back: finished in ")
    assert "300 ms per answer" in row["flags"]


def test_a_held_session_takes_no_place_in_the_quota(client):
    """quality-quota has one place: a junk session completes without taking it, so the next
    participant can take part and complete; after them the study is full."""
    slug = "quality-quota"
    junk = started(client, slug, prolific=pid())
    answer_all(client, junk, rt_ms=0)
    backdate(client, junk, minutes=1)
    assert finish(client, junk).json()["held"] is True
    honest = started(client, slug, prolific=pid())
    for trial, value in zip(honest["trials"], (3, 6), strict=True):
        body = {"trial_index": trial["index"], "value": value, "rt_ms": 900, "plays": 1}
        body["idempotency_key"] = uuid.uuid4().hex
        assert client.post(f"/api/participants/{honest['token']}/responses", json=body).is_success
    backdate(client, honest, minutes=1)
    done = finish(client, honest).json()
    assert done["completion_code"] == "QU0TA1" and done["held"] is False
    full = begin(client, slug, prolific=pid())
    assert full.status_code == 403 and "this study is full" in full.text


def test_an_approval_by_the_experimenter_releases_the_code(client):
    state = started(client, SLUG, prolific=pid())
    take_part(client, state, rt_ms=0)
    backdate(client, state, minutes=1)
    assert finish(client, state).json()["held"] is True
    number = participant(client, state).id
    with client.app.state.db.sessions() as session:
        decide(session, SLUG, number, "include", "looked at the answers: a fast but real rater")
        session.commit()
    assert state_code(client, state) == CODE
    done = finish(client, state).json()
    assert done["completion_code"] == CODE and done["redirect_url"].endswith(f"cc={CODE}")
    row = listed(client)[number]
    assert row["completion_code"] == CODE
    assert row["flags"] == "approved by the experimenter: 4 of 4 answers faster than 150 ms"
    roster = client.get(f"/admin/e/{SLUG}/participants", headers=admin())
    [entry] = roster.json()["rows"]  # the dashboard's live table says why it was held
    assert entry["held"] == "4 of 4 answers faster than 150 ms"


def test_a_bot_is_not_held_to_the_clock_but_to_the_answer_rules(database_url, experiments_dir):
    settings = {"admin_token": TOKEN, "allow_simulated": True}
    with app_client(database_url, experiments_dir, **settings) as client:
        body = {"client_id": "sim-1", "panel": {"PROLIFIC_PID": pid()}, "simulated": True}
        state = client.post(f"/api/e/{SLUG}/participants", json=body).json()
        take_part(client, state, values=[4, 4, 4, 4])  # at once, and one rating throughout
        done = finish(client, state).json()
        assert done["held"] is True and done["completion_code"] is None
        [row] = listed(client).values()
        assert row["flags"].endswith("code held back: the same answer on all 4 trials")


@pytest.mark.slow  # `perceptlab serve` in a subprocess
def test_honest_bots_get_their_codes(database_url, experiments_dir):
    """Bots rate at random (never one rating throughout, with this seed), answer the catch
    trial as instructed and take their time to answer: none is held back."""
    live = LiveServer(database_url, experiments_dir, PERCEPTLAB_ALLOW_SIMULATED="true")
    live.start()
    try:
        design = experiments_dir / f"{SLUG}.yaml"
        summary = asyncio.run(simulate(live.url, SLUG, 4, 4, seed=5, design_file=design))
        codes = live.cli("codes", SLUG, "--format", "json")
    finally:
        live.stop()
    assert summary["errors"] == [] and summary["completed"] == 4
    assert codes.returncode == 0, codes.stderr
    rows = json.loads(codes.stdout)["rows"]
    assert [row["completion_code"] for row in rows] == [CODE] * 4
    assert all("held" not in row["flags"] for row in rows)


def test_the_prolific_review_leaves_a_held_session_to_the_experimenter(
    client, database_url, monkeypatch, capsys
):
    prolific = FakeProlific().start()
    monkeypatch.setenv("PROLIFIC_API_TOKEN", PROLIFIC_TOKEN)
    monkeypatch.setenv("PROLIFIC_API_URL", prolific.url)
    monkeypatch.setenv("DATABASE_URL", database_url)
    get_settings.cache_clear()
    try:
        study = uuid.uuid4().hex[:24]
        prolific.state.studies[study] = {"id": study, "status": "ACTIVE"}
        people = {"junk": pid(), "honest": pid()}
        submissions = {who: prolific.state.add_submission(study, p) for who, p in people.items()}
        for who, person in people.items():
            state = started(client, SLUG, prolific=person, STUDY_ID=study)
            take_part(client, state, rt_ms=0 if who == "junk" else 900)
            backdate(client, state, minutes=1)
            assert finish(client, state).status_code == 200
        assert main(["prolific", "review", SLUG, study, "--apply"]) == 0
        out = capsys.readouterr().out
        lines = {line.split()[1]: line for line in out.splitlines()[:-1]}
        junk, honest = (submissions[who]["id"] for who in ("junk", "honest"))
        assert lines[honest].startswith("approve ")
        assert lines[junk].startswith("leave ")
        assert "its code was held back (4 of 4 answers faster than 150 ms)" in lines[junk]
        assert submissions["junk"]["status"] == "AWAITING REVIEW"  # neither paid nor rejected
        assert submissions["honest"]["status"] == "APPROVED"
    finally:
        prolific.stop()
        get_settings.cache_clear()


def write(tmp_path, quality: str):
    path = tmp_path / "d.yaml"
    path.write_text(
        "slug: d\ntitle: D\nscale: {type: likert}\nstimuli:\n  - {id: a, file: a.mp4}\n"
        f"quality:\n{quality}"
    )
    return path


def test_the_quality_block_is_checked_with_file_line_and_column(tmp_path):
    path = write(tmp_path, "  straight_lining: 1\n  max_fast_share: 2\n  fast_rt: 100\n")
    with pytest.raises(DesignError) as caught:
        load_design(path, check_files=False)
    found = sorted(str(problem) for problem in caught.value.problems)
    assert len(found) == 3
    assert found[0].startswith(f"{path}:7:20: quality.straight_lining:")
    assert found[1].startswith(f"{path}:8:19: quality.max_fast_share:")
    assert found[2] == f"{path}:9:3: quality.fast_rt: unknown key"
    assert load_design(write(tmp_path, "  {}\n"), check_files=False).design.quality is not None
