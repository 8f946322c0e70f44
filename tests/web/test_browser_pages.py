"""Pages made for people, in Debian's Chromium: a mistyped link, a study that has ended, a full
study, a server without its database and a finished session each get an HTML page saying what
happened and what to do; a program asking the same URL gets the JSON error."""

from __future__ import annotations

import uuid

import httpx
import pytest
from helpers.browser import rate_likert, wait_screen
from helpers.servers import LiveServer
from helpers.taking_part import finish_on_panel
from perceptlab.server.store.models import Experiment
from sqlalchemy import create_engine, text
from sqlalchemy.orm import Session

EXEMPT = {"PERCEPTLAB_RATE_LIMIT_EXEMPT": '["127.0.0.1"]'}


def assert_person_page(page, status: int, reply, heading: str) -> None:
    assert reply.status == status
    assert reply.headers["content-type"].startswith("text/html")
    body = page.inner_text("body")
    assert heading in page.inner_text("h1")
    assert "detail" not in body and "{" not in body  # no raw JSON
    assert page.get_attribute("html", "lang") == "en"


def test_a_mistyped_link_gets_a_page_and_a_program_gets_json(page, live_server):
    reply = page.goto(f"{live_server.url}/e/no-such-study")
    assert_person_page(page, 404, reply, "This study cannot be found")
    assert "check the link" in page.inner_text("main")
    # The same URL for a program: the JSON error, unchanged.
    data = httpx.get(f"{live_server.url}/e/no-such-study", headers={"accept": "application/json"})
    assert data.status_code == 404
    assert data.json()["detail"][0]["type"] == "not_found"
    # Any unknown path a person opens, too.
    reply = page.goto(f"{live_server.url}/no/such/page")
    assert_person_page(page, 404, reply, "This study cannot be found")


def test_a_study_that_has_ended_gets_a_page(page, live_server):
    engine = create_engine(live_server.database_url)
    with Session(engine) as session, session.begin():  # a study once served here, now removed
        session.add(Experiment(slug="old-study"))
    engine.dispose()
    reply = page.goto(f"{live_server.url}/e/old-study")
    assert_person_page(page, 403, reply, "This study takes no more participants")
    assert "this study has ended" in page.inner_text("main")


def test_a_full_panel_study_says_so_before_the_consent_and_lets_running_sessions_resume(
    page, sqlite_url, experiments_dir
):
    server = LiveServer(sqlite_url, experiments_dir, **EXEMPT)
    server.start()
    try:
        url = f"{server.url}/api/e/quota-panel/participants"
        for number in range(30):  # three cells of ten: every place is taken
            body = {"client_id": uuid.uuid4().hex, "panel": {"PROLIFIC_PID": f"{number:024x}"}}
            assert httpx.post(url, json=body).status_code == 200
        reply = page.goto(f"{server.url}/e/quota-panel?PROLIFIC_PID=0000000000000000000000ee")
        assert_person_page(page, 403, reply, "This study takes no more participants")
        assert "please return your submission on Prolific" in page.inner_text("main")
        # Someone already taking part is not turned away: their page loads and resumes.
        reply = page.goto(f"{server.url}/e/quota-panel?PROLIFIC_PID={3:024x}")
        assert reply.status == 200
        wait_screen(page, "instructions")  # this design asks for no consent
    finally:
        server.stop()


def test_a_finished_panel_participant_who_comes_back_gets_the_finished_page(page, live_server):
    person = "d0000000000000000000d0e1"
    finish_on_panel(live_server, person)
    # Back at the study's link in another browser (no token kept): not the consent again.
    reply = page.goto(f"{live_server.url}/e/prolific-test?PROLIFIC_PID={person}&STUDY_ID=s")
    assert reply.status == 200
    assert page.inner_text("h1") == "You have finished this study"
    assert "you may close this window" in page.inner_text("main")
    assert "C0MPL3TE" not in page.content()  # knowing a panel id does not give its code


def test_the_end_page_says_what_to_do_with_the_code_and_a_return_goes_back_to_it(page, live_server):
    page.goto(f"{live_server.url}/e/people-test")
    wait_screen(page, "consent")
    page.keyboard.press("Enter")
    wait_screen(page, "instructions")
    page.keyboard.press("Enter")
    for index in range(3):
        rate_likert(page, index, 4)
    wait_screen(page, "done")
    code = page.inner_text("#completion-code")
    end = page.inner_text("#screen-end")
    assert "Keep this code" in end and "You may close this window now" in end
    assert page.is_hidden("#code-panel")
    # The person comes back to the link later: the end page with the code, not the consent.
    page.goto(f"{live_server.url}/e/people-test")
    wait_screen(page, "done")
    assert page.inner_text("#completion-code") == code
    assert page.is_hidden("#screen-consent")


def test_a_person_sees_a_page_while_the_database_is_away(page, database_url, experiments_dir):
    if not database_url.startswith("postgresql"):
        pytest.skip("SQLite cannot be taken away from a running server; PostgreSQL can")
    server = LiveServer(database_url, experiments_dir)
    server.start()
    name = database_url.rsplit("/", 1)[1]
    admin = create_engine(database_url.rsplit("/", 1)[0] + "/test", isolation_level="AUTOCOMMIT")
    try:
        with admin.connect() as connection:
            connection.execute(text(f'ALTER DATABASE "{name}" ALLOW_CONNECTIONS false'))
            connection.execute(
                text(
                    "SELECT pg_terminate_backend(pid) FROM pg_stat_activity "
                    "WHERE datname = :name AND pid <> pg_backend_pid()"
                ),
                {"name": name},
            )
        reply = page.goto(f"{server.url}/e/prolific-test?PROLIFIC_PID=someone", timeout=40_000)
        assert_person_page(page, 503, reply, "The study server cannot be reached right now")
        assert "answers you already gave are stored" in page.inner_text("main")
        assert page.get_attribute("meta[http-equiv='refresh']", "content") == "15"
    finally:
        with admin.connect() as connection:
            connection.execute(text(f'ALTER DATABASE "{name}" ALLOW_CONNECTIONS true'))
        admin.dispose()
        server.stop()
