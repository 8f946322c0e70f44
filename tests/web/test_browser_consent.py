"""The right to decline and to withdraw, in Debian's Chromium, checked in the database: "I do
not agree" stores nothing (and takes a panel's no-consent path); "Stop and withdraw" asks first,
then erases the participant's rows (`withdrawal: delete`) or keeps them marked (`keep`); and
`perceptlab delete` erases one person on request. Each erasure is logged without who it was."""

from __future__ import annotations

import json
import uuid
from collections.abc import Sequence

import httpx
from helpers.browser import rate_likert, wait_screen
from perceptlab.server.review.decisions import decide
from perceptlab.server.store.models import (
    Answer,
    Decision,
    Erasure,
    Event,
    Participant,
    Response,
    Trial,
)
from sqlalchemy import create_engine, func, select
from sqlalchemy.orm import Session


def counts(url: str) -> dict[str, int]:
    engine = create_engine(url)
    with Session(engine) as session:
        found = {
            model.__tablename__: session.scalar(select(func.count()).select_from(model))
            for model in (Participant, Trial, Response, Event, Answer, Erasure, Decision)
        }
    engine.dispose()
    return found


def erasures(url: str) -> Sequence[Erasure]:
    engine = create_engine(url)
    with Session(engine) as session:
        found = session.scalars(select(Erasure).order_by(Erasure.id)).all()
    engine.dispose()
    return found


def test_declining_stores_nothing_and_says_the_window_may_be_closed(page, live_server):
    page.goto(f"{live_server.url}/e/people-test")
    wait_screen(page, "consent")
    assert page.is_visible("#consent-decline")
    page.keyboard.press("Tab")  # from "I agree" (focused) to "I do not agree"
    assert page.evaluate("document.activeElement.id") == "consent-decline"
    page.keyboard.press("Enter")
    wait_screen(page, "declined")
    text = page.inner_text("#screen-declined")
    assert "Nothing about you was stored" in text and "You may close this window" in text
    assert page.is_hidden("#screen-declined .panel-return")  # a link study has no panel
    assert counts(live_server.database_url)["participants"] == 0


def test_declining_on_prolific_goes_back_with_the_no_consent_code(page, live_server):
    sent = []
    page.route(
        "https://app.prolific.com/**",
        lambda route: (sent.append(route.request.url), route.fulfill(status=200, body="prolific")),
    )
    page.goto(f"{live_server.url}/e/people-panel?PROLIFIC_PID=nocon1&STUDY_ID=s&SESSION_ID=x")
    wait_screen(page, "consent")
    page.click("#consent-decline")
    page.wait_for_url("https://app.prolific.com/**")
    assert sent == ["https://app.prolific.com/submissions/complete?cc=NOCONSENT"]
    assert counts(live_server.database_url)["participants"] == 0


def test_withdrawing_asks_first_then_erases_every_row_and_logs_no_one(page, live_server):
    page.goto(f"{live_server.url}/e/people-test")
    wait_screen(page, "consent")
    page.keyboard.press("Enter")
    wait_screen(page, "instructions")
    assert page.is_visible("#withdraw-open")  # there at any time once the session runs
    page.keyboard.press("Enter")
    rate_likert(page, 0, 6)
    rate_likert(page, 1, 2)
    page.wait_for_selector("body[data-trial='2'][data-phase='ready']")
    page.evaluate("window.dispatchEvent(new Event('blur'))")  # the page records focus_lost
    page.wait_for_selector("body[data-outbox='0']")
    before = counts(live_server.database_url)
    assert before["participants"] == 1 and before["responses"] == 2 and before["events"] > 0
    client_id = page.evaluate("localStorage.getItem('perceptlab.client')")

    page.click("#withdraw-open")
    wait_screen(page, "withdraw")
    assert "everything you have answered in this study is deleted" in page.inner_text("main")
    page.keyboard.press("Enter")  # Enter is the safe choice: go on
    page.wait_for_selector("body[data-trial='2'][data-phase='ready']")
    assert counts(live_server.database_url)["participants"] == 1

    page.click("#withdraw-open")
    wait_screen(page, "withdraw")
    page.click("#withdraw-confirm")
    wait_screen(page, "withdrawn")
    assert "Your answers have been deleted" in page.inner_text("#screen-withdrawn")
    assert page.is_hidden("#withdraw-bar")
    after = counts(live_server.database_url)
    assert {name: after[name] for name in ("participants", "trials", "responses", "events")} == {
        "participants": 0,
        "trials": 0,
        "responses": 0,
        "events": 0,
    }
    (erasure,) = erasures(live_server.database_url)
    assert (erasure.experiment, erasure.reason) == ("people-test", "withdrawn")
    assert erasure.rows["responses"] == 2 and erasure.rows["trials"] == 3
    assert erasure.rows["participants"] == 1
    assert client_id not in json.dumps(erasure.rows)
    # A reload does not bring the session back: the page starts afresh at the consent.
    page.reload()
    wait_screen(page, "consent")


def test_withdrawing_under_keep_keeps_the_answers_marked_and_no_second_start(page, live_server):
    member = "cee0e0000000000000000001"
    link = f"{live_server.url}/e/people-panel?PROLIFIC_PID={member}&STUDY_ID=s&SESSION_ID=x"
    page.goto(link)
    wait_screen(page, "consent")
    page.keyboard.press("Enter")
    wait_screen(page, "instructions")
    page.keyboard.press("Enter")
    rate_likert(page, 0, 5)
    page.wait_for_selector("body[data-trial='1'][data-phase='ready']")
    page.click("#withdraw-open")
    wait_screen(page, "withdraw")
    assert "the answers you have given so far are kept" in page.inner_text("main")
    page.click("#withdraw-confirm")
    wait_screen(page, "withdrawn")
    text = page.inner_text("#screen-withdrawn")
    assert "The answers you gave are kept" in text
    assert "return your submission on Prolific" in text
    engine = create_engine(live_server.database_url)
    with Session(engine) as session:
        person = session.scalar(select(Participant))
        assert person.client_id == f"prolific:{member}" and person.withdrawn_at is not None
        assert person.completed_at is None
        values = session.scalars(select(Response.value)).all()
    engine.dispose()
    assert values == [5]
    # The same panel id cannot start again.
    page.goto(link)
    wait_screen(page, "consent")
    page.keyboard.press("Enter")
    wait_screen(page, "closed")
    assert "you withdrew from this study" in page.inner_text("#screen-closed")


def test_perceptlab_delete_erases_one_person_everywhere_and_leaves_the_others(live_server):
    base = f"{live_server.url}/api"
    states = []
    for _ in range(2):
        state = httpx.post(
            f"{base}/e/people-test/participants", json={"client_id": uuid.uuid4().hex}
        ).json()
        for trial in state["trials"]:
            body = {"trial_index": trial["index"], "value": 4, "rt_ms": 1, "plays": 1}
            body["idempotency_key"] = uuid.uuid4().hex
            assert httpx.post(f"{base}/participants/{state['token']}/responses", json=body)
        event = {"kind": "focus_lost", "detail": {}, "trial_index": 0}
        httpx.post(f"{base}/participants/{state['token']}/events", json=event)
        states.append(state)
    engine = create_engine(live_server.database_url)
    with Session(engine) as session:
        first = session.scalar(select(Participant).where(Participant.token == states[0]["token"]))
        number, kept_id = first.id, states[1]["token"]
        # The experimenter's decision on this person is a row about them too.
        decide(session, "people-test", number, "exclude", "asked to be deleted")
        session.commit()
    engine.dispose()

    done = live_server.cli("delete", "people-test", "--participant", str(number))
    assert done.returncode == 0, done.stderr
    erased = "erased from people-test: 3 responses, 3 trials, 1 events, 1 decisions, 0 answers"
    assert erased in done.stdout
    left = counts(live_server.database_url)
    assert left["participants"] == 1 and left["responses"] == 3 and left["trials"] == 3
    assert left["events"] == 1 and left["decisions"] == 0
    assert httpx.get(f"{base}/participants/{states[0]['token']}").status_code == 404
    assert httpx.get(f"{base}/participants/{kept_id}").status_code == 200
    (erasure,) = erasures(live_server.database_url)
    assert erasure.reason == "request" and erasure.experiment == "people-test"
    # Asking again: nothing is left to erase, and it says so.
    again = live_server.cli("delete", "people-test", "--participant", str(number))
    assert again.returncode == 1 and f"no participant '{number}'" in again.stderr
