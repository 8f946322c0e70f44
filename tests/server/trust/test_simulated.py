"""Simulated participants on panel designs, only where the server allows them, and a too-fast
refusal that says nothing of the session's cell. On SQLite and PostgreSQL."""

from __future__ import annotations

import re
import uuid

from helpers.prolific_fake import TOKEN as PROLIFIC_TOKEN
from helpers.prolific_fake import FakeProlific
from helpers.taking_part import answer_all, app_client, backdate, begin, finish, participant
from perceptlab.server.data.codes import completion_codes
from perceptlab.server.data.export import export_rows
from perceptlab.server.store.models import Participant
from sqlalchemy import func, select

TOKEN = "t0ken-for-the-simulated-tests"


def simulated_start(client, slug: str, **panel: str):
    body = {"client_id": f"sim-{uuid.uuid4().hex}", "panel": panel, "simulated": True}
    return client.post(f"/api/e/{slug}/participants", json=body)


def stored(client) -> int:
    with client.app.state.db.sessions() as session:
        return session.scalar(select(func.count()).select_from(Participant))


def test_a_simulated_start_on_a_panel_design_is_refused_unless_the_server_allows_it(
    database_url, experiments_dir
):
    with app_client(database_url, experiments_dir, admin_token=TOKEN) as client:
        refused = simulated_start(client, "prolific-test", PROLIFIC_PID=uuid.uuid4().hex[:24])
        assert refused.status_code == 403
        [detail] = refused.json()["detail"]
        assert detail["loc"] == ["simulated"] and "PERCEPTLAB_ALLOW_SIMULATED=true" in detail["msg"]
        worker = simulated_start(client, "mturk-test", workerId="A1B2C3D4E5F6G7", assignmentId="X")
        assert worker.status_code == 403
        assert stored(client) == 0  # nothing kept of a refused start
        # A link design has no panel id to make up: the mark only labels the session.
        assert simulated_start(client, "assign-test").status_code == 200


def test_an_allowed_bot_on_a_panel_design_is_marked_and_not_judged_by_the_clock(
    database_url, experiments_dir
):
    settings = {"admin_token": TOKEN, "allow_simulated": True}
    with app_client(database_url, experiments_dir, **settings) as client:
        reply = simulated_start(client, "prolific-test", PROLIFIC_PID=uuid.uuid4().hex[:24])
        assert reply.status_code == 200, reply.text
        state = reply.json()
        answer_all(client, state)  # at once: a bot does not wait for its clips
        done = finish(client, state)
        assert done.status_code == 200 and done.json()["completion_code"] == "C0MPL3TE"
        assert participant(client, state).simulated
        with client.app.state.db.sessions() as session:
            _, rows = export_rows(session, "prolific-test")
            _, codes = completion_codes(session, "prolific-test")
        assert rows and {row["simulated"] for row in rows} == {True}
        assert codes[0]["flags"].startswith("simulated")


def test_the_too_fast_refusal_is_worded_alike_for_every_session(database_url, experiments_dir):
    """Two designs whose clips take different times: one wording, no figure in it."""
    with app_client(database_url, experiments_dir, admin_token=TOKEN) as client:
        refusals = []
        for slug in ("prolific-test", "quality-panel"):
            reply = begin(client, slug, prolific=uuid.uuid4().hex[:24])
            assert reply.status_code == 200, reply.text
            state = reply.json()
            answer_all(client, state)
            early = finish(client, state)
            assert early.status_code == 409
            refusals.append(early.json()["detail"][0]["msg"])
            backdate(client, state, minutes=1)
            assert finish(client, state).status_code == 200  # later, it completes
        assert refusals[0] == refusals[1]
        assert "faster than its clips" in refusals[0] and not re.search(r"\d", refusals[0])


def test_an_allowed_bot_skips_the_prolific_check_but_not_the_id_format(
    database_url, experiments_dir
):
    """With a Prolific token set, a person's made-up PID is refused (no submission); a bot's,
    where bots are allowed, is not asked about (it is on no panel) but must look like one."""
    prolific = FakeProlific().start()
    try:
        settings = {
            "prolific_api_token": PROLIFIC_TOKEN,
            "prolific_api_url": prolific.url,
            "allow_simulated": True,
        }
        with app_client(database_url, experiments_dir, **settings) as client:
            study = prolific.state.add_study("https://lab.example/e/quota-panel")["id"]
            person = begin(client, "quota-panel", prolific=uuid.uuid4().hex[:24], STUDY_ID=study)
            assert person.status_code == 403
            asked = len(prolific.state.requests)
            bot = simulated_start(
                client, "quota-panel", PROLIFIC_PID=uuid.uuid4().hex[:24], STUDY_ID=study
            )
            assert bot.status_code == 200, bot.text
            assert len(prolific.state.requests) == asked  # Prolific was not asked
            malformed = simulated_start(client, "quota-panel", PROLIFIC_PID="not-a-pid")
            assert malformed.status_code == 422
            assert stored(client) == 1
    finally:
        prolific.stop()
