"""Panels end to end in Chromium (Prolific-style redirect, MTurk-style preview, iframe and form
POST), a reload resuming but another browser not, exclusion lists, and balanced assignment under
50 simultaneous starts."""

from __future__ import annotations

import asyncio
import functools
import http.server
import threading
import uuid
from collections import Counter
from concurrent.futures import ThreadPoolExecutor
from urllib.parse import parse_qs

import httpx
import pytest
from helpers.browser import rate_likert, wait_screen
from helpers.servers import LiveServer
from perceptlab.server.store.db import make_engine, make_sessionmaker
from perceptlab.server.store.models import Participant
from sqlalchemy import select


def take_trials(target, indices) -> None:
    for index in indices:
        rate_likert(target, index, 3)


def test_prolific_parameters_in_completion_redirect_out_a_reload_resumes_another_browser_not(
    browser,
    live_server,
):
    pid = "5f0c" + uuid.uuid4().hex[:20]
    url = f"{live_server.url}/e/prolific-test?PROLIFIC_PID={pid}&STUDY_ID=st1&SESSION_ID=se1"
    context = browser.new_context()
    captured: list[str] = []

    def complete(route):
        captured.append(route.request.url)
        route.fulfill(status=200, body="completed on the panel")

    context.route("https://app.prolific.com/**", complete)
    first = context.new_page()
    first.goto(url)
    wait_screen(first, "consent")
    first.keyboard.press("Enter")
    wait_screen(first, "instructions")
    first.keyboard.press("Enter")
    take_trials(first, [0])
    first.wait_for_selector("body[data-outbox='0']")
    # Another browser with the same Prolific id holds no resume secret: told to go back, no token.
    second = browser.new_context().new_page()
    second.goto(url)
    wait_screen(second, "consent")
    second.keyboard.press("Enter")
    wait_screen(second, "closed")
    assert "continue it in the browser where you started" in second.inner_text("#closed-text")
    # The same browser, reloaded, resumes at trial 1 and never restarts.
    first.goto(url)
    first.wait_for_selector("body[data-trial='1'][data-phase='ready']")
    take_trials(first, [1, 2])
    first.wait_for_url("https://app.prolific.com/**")
    assert captured == ["https://app.prolific.com/submissions/complete?cc=C0MPL3TE"]
    engine = make_engine(live_server.database_url)
    with make_sessionmaker(engine)() as session:
        [participant] = session.scalars(
            select(Participant).where(Participant.client_id == f"prolific:{pid}")
        )
        assert participant.panel == {"PROLIFIC_PID": pid, "STUDY_ID": "st1", "SESSION_ID": "se1"}
        assert participant.completed_at is not None and participant.browser_id != pid


@pytest.fixture
def panel_server(sqlite_url, experiments_dir, tmp_path):
    """A live server, and the panel's own page that frames it, served from another loopback
    origin (the server allows that origin as a frame ancestor)."""
    (tmp_path / "hit.html").write_text("")  # written once the study's URL is known
    handler = functools.partial(http.server.SimpleHTTPRequestHandler, directory=str(tmp_path))
    panel = http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler)
    threading.Thread(target=panel.serve_forever, daemon=True).start()
    origin = f"http://127.0.0.1:{panel.server_port}"
    # The panel's origins: the page that frames the study, and where the form posts back to.
    ancestors = f'["{origin}", "https://panel.test"]'
    server = LiveServer(sqlite_url, experiments_dir, PERCEPTLAB_FRAME_ANCESTORS=ancestors)
    server.panel_page = (tmp_path / "hit.html", f"{origin}/hit.html")
    server.start()
    yield server
    server.stop()
    panel.shutdown()


@pytest.mark.slow
def test_mturk_preview_then_a_session_inside_an_iframe_ends_with_the_form_post(
    browser,
    panel_server,
):
    live_server = panel_server
    base = f"{live_server.url}/e/mturk-test"
    preview = browser.new_context().new_page()
    preview.goto(f"{base}?assignmentId=ASSIGNMENT_ID_NOT_AVAILABLE&hitId=H1")
    wait_screen(preview, "preview")
    assert "Rate three short clips." in preview.inner_text("#screen-preview")

    context = browser.new_context()
    posted: list[tuple[str, str]] = []

    def submit(route):
        posted.append((route.request.url, route.request.post_data))
        route.fulfill(status=200, body="submitted")

    query = "workerId=A1W42&assignmentId=A7&hitId=H1&turkSubmitTo=https%3A%2F%2Fpanel.test"
    hit_file, hit_url = live_server.panel_page
    hit_file.write_text(f'<iframe id="hit" src="{base}?{query}" width="900" height="700"></iframe>')
    context.route("https://panel.test/**", submit)
    page = context.new_page()
    page.goto(hit_url)
    frame = page.frame_locator("#hit")
    frame.locator("body[data-screen='consent']").wait_for()
    frame.locator("#consent-agree").focus()
    page.keyboard.press("Enter")
    frame.locator("body[data-screen='instructions']").wait_for()
    page.keyboard.press("Enter")
    for index in range(3):
        frame.locator(f"body[data-trial='{index}'][data-phase='ready']").wait_for()
        page.keyboard.press("Space")
        frame.locator(f"body[data-trial='{index}'][data-phase='rating']").wait_for()
        page.keyboard.press("6")
    deadline = 200
    while not posted and deadline:
        page.wait_for_timeout(100)
        deadline -= 1
    [(target, body)] = posted
    assert target == "https://panel.test/mturk/externalSubmit"
    assert parse_qs(body) == {"assignmentId": ["A7"], "completion_code": ["C0MPL3TE"]}


async def _post_all(url: str, slug: str, ids: list[str]) -> list[httpx.Response]:
    async with httpx.AsyncClient(timeout=60) as client:
        requests = [
            client.post(f"{url}/api/e/{slug}/participants", json={"client_id": client_id})
            for client_id in ids
        ]
        return await asyncio.gather(*requests)


def _starts(url: str, slug: str, ids: list[str]) -> list[httpx.Response]:
    """All starts at once, from a thread of its own (Playwright holds this thread's loop)."""
    with ThreadPoolExecutor(1) as pool:
        return pool.submit(asyncio.run, _post_all(url, slug, ids)).result()


def test_fifty_simultaneous_starts_fill_three_levels_evenly(postgres_or_sqlite_server):
    server = postgres_or_sqlite_server
    replies = _starts(server.url, "assign-test", [uuid.uuid4().hex for _ in range(50)])
    assert [reply.status_code for reply in replies] == [200] * 50
    with make_sessionmaker(make_engine(server.database_url))() as session:
        levels = [b["character"] for b in session.scalars(select(Participant.between))]
    assert sorted(Counter(levels).values()) == [16, 17, 17]
    # The quota is 20 per level: ten more starts fill it, the rest are turned away politely.
    more = _starts(server.url, "assign-test", [uuid.uuid4().hex for _ in range(15)])
    assert Counter(reply.status_code for reply in more) == {200: 10, 403: 5}
    refused = next(reply for reply in more if reply.status_code == 403).json()
    assert refused["detail"][0]["type"] == "closed"


def test_people_of_an_excluded_experiment_are_turned_away(client):
    body = {"client_id": "P-1", "panel": {"PROLIFIC_PID": "5f0c0000000000000000cafe"}}
    taken = client.post("/api/e/prolific-test/participants", json=body)
    assert taken.status_code == 200
    refused = client.post("/api/e/assign-test/participants", json={"client_id": "P-1"})
    assert refused.status_code == 403
    assert refused.json()["detail"][0] == {
        "loc": ["client_id"],
        "msg": "you took part in a related study, so you cannot take this one",
        "type": "excluded",
    }
    assert client.post("/api/e/assign-test/participants", json={"client_id": "P-2"}).is_success


def test_a_custom_panel_gets_its_parameters_back_in_the_completion_url(browser, live_server):
    context = browser.new_context()
    captured: list[str] = []

    def complete(route):
        captured.append(route.request.url)
        route.fulfill(status=200, body="done")

    context.route("https://panel.example/**", complete)
    page = context.new_page()
    page.goto(f"{live_server.url}/e/custom-test?pid=member-42&wave=3")
    wait_screen(page, "consent")
    page.keyboard.press("Enter")
    wait_screen(page, "instructions")
    page.keyboard.press("Enter")
    take_trials(page, [0, 1])
    page.wait_for_url("https://panel.example/**")
    assert captured == ["https://panel.example/done?code=CUST0M&pid=member-42&wave=3"]
    with make_sessionmaker(make_engine(live_server.database_url))() as session:
        [participant] = session.scalars(select(Participant))
    assert participant.client_id == "custom:member-42"
    assert participant.panel == {"pid": "member-42", "wave": "3"}
