"""Questionnaires, in Debian's Chromium, by keyboard alone: items before the instructions and
after the last trial, checked on the server like a rating (a wrong answer stores nothing), a
reload asking only what is unanswered, exported as a participants table."""

from __future__ import annotations

import csv
import io
import json
import uuid

import httpx
from helpers.browser import check_screen, rate_likert, wait_screen
from perceptlab.server.store.models import Answer
from sqlalchemy import create_engine, func, select
from sqlalchemy.orm import Session


def stored_answers(url: str) -> int:
    engine = create_engine(url)
    with Session(engine) as session:
        found = session.scalar(select(func.count()).select_from(Answer))
    engine.dispose()
    return found


def test_a_questionnaire_before_and_after_by_keyboard_exported_per_participant(page, live_server):
    page.goto(f"{live_server.url}/e/people-questions")
    wait_screen(page, "consent")
    page.keyboard.press("Enter")
    wait_screen(page, "questions")
    check_screen(page, "questions, before")
    assert page.evaluate("document.activeElement.name") == "age"  # the first item has focus
    page.keyboard.type("7")  # below the bounds: the browser says so, nothing is sent
    page.keyboard.press("Enter")
    assert page.evaluate("document.querySelector('input[name=age]').validity.valid") is False
    assert stored_answers(live_server.database_url) == 0
    page.keyboard.press("Backspace")
    page.keyboard.type("34")
    page.keyboard.press("Tab")  # into the handedness group: the first option
    page.keyboard.press("ArrowDown")  # arrows move within a radio group: "right"
    page.keyboard.press("Tab")  # the optional text
    page.keyboard.type("Kiwi")
    page.keyboard.press("Enter")
    wait_screen(page, "instructions")
    # A reload now asks nothing again: the items are answered.
    page.reload()
    wait_screen(page, "trial")
    page.goto(f"{live_server.url}/e/people-questions")
    page.wait_for_selector("body[data-trial='0'][data-phase='ready']")
    rate_likert(page, 0, 2)
    rate_likert(page, 1, 6)
    wait_screen(page, "questions")  # the item asked after the trials
    assert "How tired are you now?" in page.inner_text("#screen-questions")
    page.keyboard.press("Enter")  # nothing chosen: the required item keeps the form
    assert page.is_visible("#screen-questions")
    assert page.evaluate("[document.activeElement.name, document.activeElement.value]") == [
        "tired",
        "1",
    ]
    check_screen(page, "questions, after")
    page.keyboard.press("ArrowRight")  # arrows choose within the group: 2, then 3
    page.keyboard.press("ArrowRight")
    page.keyboard.press("Enter")
    wait_screen(page, "done")

    table = live_server.cli("participants", "people-questions")
    assert table.returncode == 0, table.stderr
    (row,) = list(csv.DictReader(io.StringIO(table.stdout)))
    assert (row["age"], row["handedness"], row["nickname"], row["tired"]) == (
        "34",
        "right",
        "Kiwi",
        "3",
    )
    assert row["completed_at"].endswith("Z") and row["withdrawn_at"] == ""
    as_json = json.loads(
        live_server.cli("participants", "people-questions", "--format", "json").stdout
    )
    assert as_json["rows"][0]["age"] == 34 and as_json["rows"][0]["tired"] == 3
    assert as_json["columns"][-4:] == ["age", "handedness", "nickname", "tired"]


def test_a_wrong_answer_is_refused_with_its_reason_and_stores_nothing(live_server):
    base = f"{live_server.url}/api"
    state = httpx.post(
        f"{base}/e/people-questions/participants", json={"client_id": uuid.uuid4().hex}
    ).json()
    url = f"{base}/participants/{state['token']}/answers"
    bad = {"answers": {"age": 150, "handedness": "right"}}
    reply = httpx.post(url, json=bad)
    assert reply.status_code == 422
    assert reply.json()["detail"][0]["loc"] == ["answers", "age"]
    assert "must be a whole number from 18 to 99" in reply.json()["detail"][0]["msg"]
    assert httpx.post(url, json={"answers": {"handedness": "sideways"}}).status_code == 422
    assert httpx.post(url, json={"answers": {"shoe_size": 42}}).status_code == 422
    assert httpx.post(url, json={"answers": {"nickname": "x" * 21}}).status_code == 422
    assert stored_answers(live_server.database_url) == 0
    good = httpx.post(url, json={"answers": {"age": "41", "handedness": "left"}})
    assert good.status_code == 200 and good.json() == {"answered": ["age", "handedness"]}
    assert httpx.get(url).json() == {"answered": ["age", "handedness"]}
    assert stored_answers(live_server.database_url) == 2
