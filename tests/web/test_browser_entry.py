"""A study a newcomer cannot start says so on its first screen, before the consent, in Debian's
Chromium: paused or closed (`perceptlab recruiting`), an MTurk-style link without its workerId,
a Prolific link without its PROLIFIC_PID; in the study's language; and a session already
started still resumes on a paused study."""

from __future__ import annotations

import time

from helpers.browser import rate_likert, wait_screen
from perceptlab.server.participation.recruiting_seen import RECENT_S


def recruiting(server, action: str, slug: str) -> None:
    done = server.cli("recruiting", action, slug)
    assert done.returncode == 0, done.stderr
    time.sleep(RECENT_S)  # made in another process: pages show it this much later at most


def first_screen(page, url: str) -> str:
    """The text of the closed screen the page opens on (never the consent)."""
    page.goto(url)
    wait_screen(page, "closed")
    assert page.is_hidden("#screen-consent") and page.is_hidden("#withdraw-bar")
    return page.inner_text("#screen-closed")


def test_a_paused_or_closed_study_says_so_before_the_consent(page, live_server):
    url = f"{live_server.url}/e/people-test"
    recruiting(live_server, "pause", "people-test")
    text = first_screen(page, url)
    assert "This study is paused and takes no new participants just now" in text
    recruiting(live_server, "close", "people-test")
    assert "This study is closed and takes no more participants" in first_screen(page, url)
    recruiting(live_server, "resume", "people-test")
    page.goto(url)
    wait_screen(page, "consent")


def test_a_panel_link_without_its_id_says_where_to_open_the_study(page, live_server):
    text = first_screen(page, f"{live_server.url}/e/mturk-test?assignmentId=A1&hitId=H1")
    assert "This study is taken through MTurk" in text and "workerId" in text
    text = first_screen(page, f"{live_server.url}/e/prolific-test?STUDY_ID=s&SESSION_ID=x")
    assert "This study is taken through Prolific" in text and "PROLIFIC_PID" in text


def test_the_first_screen_speaks_the_studys_language(page, live_server):
    recruiting(live_server, "pause", "people-de")
    text = first_screen(page, f"{live_server.url}/e/people-de")
    assert "Diese Studie ist pausiert" in text and "Vielen Dank für Ihr Interesse" in text


def test_a_started_session_resumes_on_a_paused_study(page, live_server):
    url = f"{live_server.url}/e/people-test"
    page.goto(url)
    wait_screen(page, "consent")
    page.keyboard.press("Enter")
    wait_screen(page, "instructions")
    page.keyboard.press("Enter")
    rate_likert(page, 0, 4)
    page.wait_for_selector("body[data-trial='1'][data-phase='ready']")
    recruiting(live_server, "pause", "people-test")
    page.reload()
    rate_likert(page, 1, 5)
    rate_likert(page, 2, 6)
    wait_screen(page, "done")
