"""Faults during a real session in Debian's Chromium: a minute offline, a reload while responses
still wait in the outbox, and the server SIGKILLed and restarted. Each session is finished by
keyboard and the export must equal what was pressed: every trial once, nothing lost.
"""

from __future__ import annotations

import csv
import io
import random
import time

import pytest
from helpers.browser import rate_likert, session_state, wait_screen

TRIALS = 20  # the demo: 2 practice trials and 18 rated ones, 7-point Likert
OFFLINE_S = 60


@pytest.fixture
def context(browser):  # Debian's Chromium, from conftest
    context = browser.new_context()
    yield context
    context.close()


@pytest.fixture
def page(context):
    page = context.new_page()
    page.set_default_timeout(30_000)
    errors: list[str] = []
    page.on("pageerror", lambda error: errors.append(str(error)))
    yield page
    assert not errors, f"JavaScript errors: {errors}"


def begin(page, url: str) -> None:
    page.goto(f"{url}/e/demo")
    wait_screen(page, "consent")
    page.keyboard.press("Enter")
    wait_screen(page, "instructions")
    page.keyboard.press("Enter")


def answer(page, index: int, pressed: dict[int, int], rng: random.Random) -> None:
    if index == 2:  # the interlude between the practice and the rated trials
        wait_screen(page, "interlude")
        page.keyboard.press("Enter")
    pressed[index] = rng.randint(1, 7)
    rate_likert(page, index, pressed[index])


def outbox_size(page) -> int:
    return int(page.get_attribute("body", "data-outbox") or "0")


def finish_and_check(page, server, pressed: dict[int, int]) -> None:
    """The end page shows the code only once the outbox is empty; the export is what was pressed."""
    page.wait_for_selector("body[data-screen='done']", timeout=60_000)
    assert page.inner_text("#completion-code") == "DEMO2026"
    assert outbox_size(page) == 0
    exported = server.cli("export", "demo", "--format", "csv")
    assert exported.returncode == 0, exported.stderr
    rows = list(csv.DictReader(io.StringIO(exported.stdout)))
    assert [int(row["trial"]) for row in rows] == list(range(TRIALS))  # each once, in order
    assert [int(float(row["response"])) for row in rows] == [pressed[i] for i in range(TRIALS)]
    assert len({row["participant"] for row in rows}) == 1


def test_a_minute_offline_mid_session_loses_nothing(page, context, live_server):
    rng, pressed = random.Random(1), {}
    begin(page, live_server.url)
    for index in range(6):
        answer(page, index, pressed, rng)
    page.wait_for_selector("body[data-trial='6'][data-phase='ready']")
    page.wait_for_timeout(500)  # trial 6 has prefetched the clips of trials 7 and 8
    # Trial 9's clip must be one this browser has not fetched: a clip already fetched is in its
    # HTTP cache, which Chromium serves offline too.
    urls = [trial["clip_url"] for trial in session_state(page, live_server, "demo")["trials"]]
    assert urls[9] not in urls[:9], "the demo shows one clip twice (two files, the same bytes?)"
    context.set_offline(True)
    for index in (6, 7, 8):  # answered from loaded clips; the responses wait in the outbox
        answer(page, index, pressed, rng)
    started = time.monotonic()
    page.wait_for_timeout(OFFLINE_S * 1000)
    assert time.monotonic() - started >= OFFLINE_S
    assert outbox_size(page) >= 3  # nothing was acknowledged offline
    # Trial 9's clip cannot be fetched: the page waits for it and retries.
    assert page.get_attribute("body", "data-phase") == "loading"
    assert page.inner_text("#progress") == "Trial 8 of 18"
    context.set_offline(False)
    for index in range(9, TRIALS):
        answer(page, index, pressed, rng)
    finish_and_check(page, live_server, pressed)


def test_a_reload_with_responses_in_the_outbox_resumes_after_them(page, live_server):
    rng, pressed = random.Random(2), {}
    begin(page, live_server.url)
    for index in range(5):
        answer(page, index, pressed, rng)
    page.wait_for_selector("body[data-trial='5'][data-phase='ready']")
    page.wait_for_timeout(500)
    # Responses cannot reach the server (the page and its clips still load).
    page.route("**/responses", lambda route: route.abort("internetdisconnected"))
    for index in (5, 6):
        answer(page, index, pressed, rng)
    assert outbox_size(page) >= 2
    page.reload()
    page.wait_for_selector("body[data-screen='trial'][data-phase='ready']")
    assert page.get_attribute("body", "data-trial") == "7"  # after the responses still pending
    assert outbox_size(page) >= 2
    page.unroute("**/responses")
    for index in range(7, TRIALS):
        answer(page, index, pressed, rng)
    finish_and_check(page, live_server, pressed)


def test_a_server_killed_and_restarted_mid_session_loses_nothing(page, live_server):
    rng, pressed = random.Random(3), {}
    begin(page, live_server.url)
    for index in range(8):
        answer(page, index, pressed, rng)
    page.wait_for_selector("body[data-trial='8'][data-phase='ready']")
    page.wait_for_timeout(500)
    live_server.process.kill()  # SIGKILL: no graceful shutdown
    live_server.process.wait(timeout=10)
    for index in (8, 9):
        answer(page, index, pressed, rng)
    page.wait_for_timeout(2000)
    assert outbox_size(page) >= 2
    live_server.start()  # the same port and database
    for index in range(10, TRIALS):
        answer(page, index, pressed, rng)
    finish_and_check(page, live_server, pressed)


def test_a_busy_server_is_waited_out_as_its_retry_after_says(page, live_server):
    """A 503 with Retry-After (a server shedding load) holds the outbox for that long, even when
    a new answer is pushed meanwhile, and the page says the answers are kept. (The 503 is
    answered in the browser's network layer: an overloaded server is not made on demand here.)"""
    rng, pressed = random.Random(4), {}
    begin(page, live_server.url)
    attempts: list[float] = []

    def busy(route):
        attempts.append(time.monotonic())
        if len(attempts) > 1:
            return route.continue_()
        refusal = '{"detail": [{"loc": ["server"], "msg": "busy", "type": "overloaded"}]}'
        route.fulfill(status=503, headers={"Retry-After": "4"}, body=refusal)

    page.route("**/responses", busy)
    answer(page, 0, pressed, rng)
    page.locator("#status").wait_for(state="visible")
    assert "Your answers are kept" in page.inner_text("#status")
    answer(page, 1, pressed, rng)  # pushed while the wait lasts: it does not cut the wait short
    pushed = time.monotonic()
    page.wait_for_selector("body[data-outbox='0']")
    assert pushed < attempts[0] + 3.5 and len(attempts) == 3, attempts
    assert attempts[1] - attempts[0] >= 3.9, attempts
    assert page.locator("#status").is_hidden()
    rows = list(csv.DictReader(io.StringIO(live_server.cli("export", "demo").stdout)))
    assert [int(float(row["response"])) for row in rows] == [pressed[0], pressed[1]]
