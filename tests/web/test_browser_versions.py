"""A session runs on its own design version, in Debian's Chromium against `perceptlab serve`:
the design is edited mid-session (a 5-point scale becomes 7 points) and the page keeps the
session's scale after a reload; a refused answer keeps the page on its trial with a message; a
stale tab (the session went on in another tab or browser) is told so and stops.
"""

from __future__ import annotations

import csv
import io
import uuid

import httpx
import pytest
from helpers.browser import play_and_wait, rate_likert, wait_screen
from helpers.servers import LiveServer
from perceptlab.server.store.db import make_engine, make_sessionmaker
from perceptlab.server.store.models import Event
from sqlalchemy import select

FIVE_POINTS = """\
slug: versions-test
title: Versions test, five points
consent: Consent of the first version.
instructions: Rate each clip from 1 to 5.
scale:
  type: likert
  points: 5
  anchors: {1: not at all, 5: completely}
  question: How natural was it, on five points?
factors:
  - {name: profile, levels: [model, linear, ease]}
stimuli:
  - {id: s-model, file: s-model.mp4, levels: {profile: model}}
  - {id: s-linear, file: s-linear.mp4, levels: {profile: linear}}
  - {id: s-ease, file: s-ease.mp4, levels: {profile: ease}}
blocks: {repetitions: 2}
clips: {dir: CLIPS}
"""
SEVEN_POINTS = (
    FIVE_POINTS.replace("five points", "seven points")
    .replace("points: 5", "points: 7")
    .replace("5: completely", "7: completely")
    .replace("from 1 to 5", "from 1 to 7")
    .replace("first version", "second version")
)
TRIALS = 6


@pytest.fixture
def versions_server(database_url, experiments_dir, tmp_path):
    """A server of one 5-point design (the prolific-test clips), on each kind of database."""
    folder = tmp_path / "experiments"
    folder.mkdir()
    clips = experiments_dir / "clips" / "prolific-test"
    design = folder / "versions-test.yaml"
    design.write_text(FIVE_POINTS.replace("CLIPS", str(clips)))
    server = LiveServer(database_url, folder, PERCEPTLAB_RATE_LIMIT_EXEMPT='["127.0.0.1"]')
    server.design, server.clips = design, clips
    server.start()
    yield server
    server.stop()


def begin(page, url: str) -> None:
    page.goto(url)
    wait_screen(page, "consent")
    page.keyboard.press("Enter")
    wait_screen(page, "instructions")
    page.keyboard.press("Enter")


def watched(page):
    """The page, with its JavaScript errors collected in `page.errors`."""
    page.errors = []
    page.on("pageerror", lambda error: page.errors.append(str(error)))
    page.set_default_timeout(20_000)
    return page


def points_shown(page) -> int:
    return page.locator("#rating-widget .likert-point").count()


def export(server: LiveServer, slug: str) -> list[dict[str, str]]:
    exported = server.cli("export", slug, "--format", "csv")
    assert exported.returncode == 0, exported.stderr
    return list(csv.DictReader(io.StringIO(exported.stdout)))


def test_a_design_edited_mid_session_keeps_the_session_on_its_version(
    page, browser, versions_server
):
    server = versions_server
    url = f"{server.url}/e/versions-test"
    begin(page, url)
    pressed = {0: 5, 1: 1, 2: 4}
    for index, value in pressed.items():
        rate_likert(page, index, value)
    page.wait_for_selector("body[data-trial='3'][data-phase='ready']")
    page.wait_for_selector("body[data-outbox='0']")

    # The experimenter edits the design (5 → 7 points); the restarted server records version 2.
    server.stop()
    server.design.write_text(SEVEN_POINTS.replace("CLIPS", str(server.clips)))
    server.start()
    served = httpx.get(f"{server.url}/api/e/versions-test/config").json()
    assert (served["version"], served["scale"]["points"]) == (2, 7)

    # The reload resumes on the session's own version: its scale, question and texts.
    page.reload()
    page.wait_for_selector("body[data-trial='3'][data-phase='ready']")
    assert points_shown(page) == 5
    assert page.inner_text("#question") == "How natural was it, on five points?"
    assert page.title() == "Versions test, five points"
    assert "1–5" in page.inner_text("#keys-text")
    play_and_wait(page, 3)
    page.keyboard.press("7")  # not a point of this session's scale: nothing happens
    assert page.get_attribute("body", "data-phase") == "rating"
    page.keyboard.press("5")
    pressed[3] = 5
    for index, value in ((4, 2), (5, 5)):
        rate_likert(page, index, value)
        pressed[index] = value
    wait_screen(page, "done")

    rows = export(server, "versions-test")
    assert [int(row["trial"]) for row in rows] == list(range(TRIALS))
    assert [int(float(row["response"])) for row in rows] == [pressed[i] for i in range(TRIALS)]
    assert {row["version"] for row in rows} == {"1"}

    # A new participant starts on the edited design.
    newcomer = watched(browser.new_context().new_page())
    begin(newcomer, url)
    newcomer.wait_for_selector("body[data-trial='0'][data-phase='ready']")
    assert points_shown(newcomer) == 7
    assert newcomer.inner_text("#question") == "How natural was it, on seven points?"
    assert newcomer.errors == []
    newcomer.context.close()


def test_a_refused_answer_keeps_the_page_on_its_trial_with_a_message(page, versions_server):
    """A page whose scale is not the session's (here: the served page altered to offer 9 points)
    sends an answer the server refuses (422). The page stays on that trial, says why, switches
    to the session's scale and asks again; nothing is stored twice or out of order."""
    server = versions_server

    def nine_points(route):
        html = route.fetch().text()
        route.fulfill(body=html.replace('"points": 5', '"points": 9'), content_type="text/html")

    page.route("**/e/versions-test", nine_points)
    begin(page, f"{server.url}/e/versions-test")
    rate_likert(page, 0, 3)
    page.wait_for_selector("body[data-outbox='0']")
    assert points_shown(page) == 9
    rate_likert(page, 1, 9)  # refused: the session's scale has 5 points
    notice = page.locator("#notice")
    notice.wait_for(state="visible")
    assert "value must be an integer from 1 to 5" in notice.inner_text()
    # Asked again at its rating: the clip has played, and this design allows no replay.
    page.wait_for_selector("body[data-trial='1'][data-phase='rating']")
    assert page.inner_text("#progress") == "Trial 2 of 6"
    assert points_shown(page) == 5
    pressed = {0: 3, 1: 4, 2: 2, 3: 1, 4: 5, 5: 3}
    page.keyboard.press(str(pressed[1]))
    page.wait_for_selector("body[data-trial='2'][data-phase='ready']")
    assert notice.is_hidden()
    for index in range(2, TRIALS):
        rate_likert(page, index, pressed[index])
    wait_screen(page, "done")
    rows = export(server, "versions-test")
    assert [int(row["trial"]) for row in rows] == list(range(TRIALS))
    assert [int(float(row["response"])) for row in rows] == [pressed[i] for i in range(TRIALS)]
    assert {row["plays"] for row in rows} == {"1"}
    # The refused answer is kept in the browser and reported to the server as an event.
    kept = page.evaluate(
        "Object.entries(localStorage).filter(([k]) => k.endsWith('.refused')).map(([, v]) => v)"
    )
    assert len(kept) == 1 and '"value":9' in kept[0]
    with make_sessionmaker(make_engine(server.database_url))() as session:
        [event] = session.scalars(select(Event).where(Event.kind == "answer_refused"))
    assert (event.trial_index, event.detail["value"], event.detail["status"]) == (1, 9, 422)
    assert event.detail["set_aside"] == [1]


def test_a_stale_tab_is_told_so_and_stops(browser, postgres_or_sqlite_server):
    """Two tabs of one browser: the one that opened the session last runs it, the other stops.
    Another browser holding this one's storage (its resume secret; a browser without it is
    turned away, tests/server/participation/test_recruitment.py) goes on: the old tab's next answer
    is refused (the
    trial is answered there) and the tab says so and stops. The export holds each trial once."""
    server = postgres_or_sqlite_server
    pid = "5f0c" + uuid.uuid4().hex[:20]
    url = f"{server.url}/e/prolific-test?PROLIFIC_PID={pid}&STUDY_ID=st&SESSION_ID=se"
    context = browser.new_context()
    first = watched(context.new_page())
    begin(first, url)
    rate_likert(first, 0, 2)
    first.wait_for_selector("body[data-outbox='0']")

    second = watched(context.new_page())  # the same browser: the same stored session
    second.goto(url)
    second.wait_for_selector("body[data-trial='1'][data-phase='ready']")
    wait_screen(first, "stale")
    assert "opened in another tab" in first.inner_text("#stale-text")
    first.keyboard.press("Space")  # a stopped tab plays nothing and sends nothing
    assert first.get_attribute("body", "data-screen") == "stale"

    # Another browser with this one's storage, the same Prolific id: resumes at trial 1.
    other = browser.new_context(storage_state=context.storage_state())
    other.route("https://app.prolific.com/**", lambda route: route.fulfill(body="done"))
    elsewhere = watched(other.new_page())
    elsewhere.goto(url)
    elsewhere.wait_for_selector("body[data-trial='1'][data-phase='ready']")
    rate_likert(elsewhere, 1, 6)
    elsewhere.wait_for_selector("body[data-outbox='0']")

    rate_likert(second, 1, 4)  # trial 1 is answered in the other browser: refused (409)
    wait_screen(second, "stale")
    assert "went on in another window or browser" in second.inner_text("#stale-text")

    rate_likert(elsewhere, 2, 7)
    elsewhere.wait_for_url("https://app.prolific.com/**")
    rows = export(server, "prolific-test")
    assert [(int(row["trial"]), int(float(row["response"]))) for row in rows] == [
        (0, 2),
        (1, 6),
        (2, 7),
    ]
    assert first.errors == second.errors == elsewhere.errors == []
    other.close()
    context.close()
