"""The dashboard in Chromium: its participant rows update by themselves as participants answer,
its buttons pause recruiting; the overview and a study's pictures from 20 simulated participants,
each with its text equivalent, without an axe-core violation, a decision confirmed and counted at
once; and in development the admin login outlives a restart."""

from __future__ import annotations

import asyncio
import os
import re
import uuid
from concurrent.futures import ThreadPoolExecutor

import httpx
import pytest
from helpers.browser import check_screen, shots
from helpers.servers import LiveServer
from perceptlab.server.participation.installation import development_admin_token
from perceptlab.server.planning.bots import simulate
from perceptlab.server.store.db import make_engine, make_sessionmaker
from playwright.sync_api import expect

TOKEN = "t0ken-for-the-browser-dashboard"
PLAYED = "2026-12-14T10:00:00Z"


@pytest.fixture
def server(sqlite_url, experiments_dir):
    live = LiveServer(
        sqlite_url,
        experiments_dir,
        PERCEPTLAB_ADMIN_TOKEN=TOKEN,
        PERCEPTLAB_RATE_LIMIT_EXEMPT='["127.0.0.1"]',
    )
    live.start()
    yield live
    live.stop()


def answer(base: str, state: dict, index: int) -> None:
    body = {
        "trial_index": index,
        "value": 5,
        "rt_ms": 800,
        "plays": 1,
        "idempotency_key": uuid.uuid4().hex,
        "rating_enabled_at": PLAYED,
    }
    reply = httpx.post(f"{base}/api/participants/{state['token']}/responses", json=body)
    assert reply.status_code == 200, reply.text


def log_in(page, base: str, token: str) -> None:
    page.goto(f"{base}/admin/login")
    page.fill("input[name=token]", token)
    page.click("button[type=submit]")
    page.wait_for_url(f"{base}/admin")


def test_the_dashboard_row_updates_by_itself_when_a_participant_answers(page, server, tmp_path):
    base = server.url
    log_in(page, base, TOKEN)
    page.evaluate("window.notReloaded = true")
    section = page.locator("#experiment-demo")
    start = {"client_id": uuid.uuid4().hex}
    state = httpx.post(f"{base}/api/e/demo/participants", json=start).json()
    number = httpx.get(
        f"{base}/admin/e/demo/participants", headers={"Authorization": f"Bearer {TOKEN}"}
    ).json()["rows"][0]["participant"]
    row = section.locator(f'[data-rows="participants"] tr[data-participant="{number}"]')
    total = len(state["trials"])
    row.locator(".progress").filter(has_text=f"0/{total}").wait_for(timeout=10_000)
    answer(base, state, 0)
    answer(base, state, 1)
    row.locator(".progress").filter(has_text=f"2/{total}").wait_for(timeout=10_000)
    assert row.locator(".state").inner_text() == "in progress"
    for trial in state["trials"][2:]:
        answer(base, state, trial["index"])
    assert httpx.post(f"{base}/api/participants/{state['token']}/complete").is_success
    row.locator(".state").filter(has_text="completed").wait_for(timeout=10_000)
    code = row.locator(".completion-code").inner_text()
    assert (
        code
        and code == httpx.get(f"{base}/api/participants/{state['token']}").json()["completion_code"]
    )
    # A pilot session appears in the pilots' table, not the participants'.
    pilot = httpx.post(f"{base}/api/e/demo/participants", json={**start, "pilot": True}).json()
    answer(base, pilot, 0)
    section.locator('[data-rows="pilots"] tr.participant').first.wait_for(timeout=10_000)
    assert section.locator('[data-rows="participants"] tr.participant').count() == 1
    assert page.evaluate("window.notReloaded") is True  # all of it without a reload
    page.screenshot(path=str(tmp_path / "dashboard.png"), full_page=True)

    # Pause from the page: the badge says so, and a new participant is turned away.
    section.locator(".recruiting-actions button[value=pause]").click()
    section.locator('[data-name="recruiting"]').filter(has_text="paused").wait_for()
    refused = httpx.post(f"{base}/api/e/demo/participants", json={"client_id": "late-one"})
    assert refused.status_code == 403 and "paused" in refused.text
    section.locator(".recruiting-actions button[value=resume]").click()
    section.locator('[data-name="recruiting"]').filter(has_text="open").wait_for()
    # Exclude the participant from the page, with a reason.
    form = section.locator("form.decision")
    form.locator("input[name=participant]").fill(str(number))
    form.locator("input[name=reason]").fill("the clips did not play on their machine")
    form.locator("button[type=submit]").click()
    row.locator(".analysis").filter(has_text="excluded by the experimenter").wait_for()
    assert page.evaluate("window.notReloaded") is True


def test_the_development_admin_login_outlives_a_restart(sqlite_url, experiments_dir):
    """No PERCEPTLAB_ADMIN_TOKEN in development: the token comes from the installation's
    secret, so the same one (and the session cookie signed with it) works after a restart."""
    engine = make_engine(sqlite_url)
    with make_sessionmaker(engine)() as session:
        token = development_admin_token(session)
    engine.dispose()
    if "PERCEPTLAB_ADMIN_TOKEN" in os.environ:
        pytest.skip("PERCEPTLAB_ADMIN_TOKEN is set here: the server would use it")
    live = LiveServer(sqlite_url, experiments_dir)
    live.start()
    try:
        with httpx.Client(base_url=live.url) as client:
            login = client.post("/admin/login", data={"token": token})
            assert login.status_code == 303
            assert "Experiments" in client.get("/admin").text
            cookie = client.cookies.get("perceptlab_admin")
    finally:
        live.stop()
    live.start()
    try:
        again = httpx.get(f"{live.url}/admin", cookies={"perceptlab_admin": cookie})
        assert again.status_code == 200 and "Experiments" in again.text
    finally:
        live.stop()


def straight_liner(base: str, slug: str, value: int, answers: int | None = None) -> None:
    """A session that gives `value` on every trial (a catch trial too), quickly; it completes
    unless it stops after `answers` answers."""
    state = httpx.post(f"{base}/api/e/{slug}/participants", json={"client_id": uuid.uuid4().hex})
    state = state.json()
    for trial in state["trials"][:answers]:
        body = {
            "trial_index": trial["index"],
            "value": value,
            "rt_ms": 150,
            "plays": 1,
            "idempotency_key": uuid.uuid4().hex,
            "rating_enabled_at": PLAYED,
        }
        assert httpx.post(f"{base}/api/participants/{state['token']}/responses", json=body)
    if answers is None:
        assert httpx.post(f"{base}/api/participants/{state['token']}/complete").is_success


def bots(base: str, folder, slug: str, participants: int, seed: int) -> dict:
    """`simulate`'s run in a thread of its own (Playwright's loop holds this one); with the
    design's file the bots know its clips, so they answer a catch trial as instructed."""
    with ThreadPoolExecutor(1) as pool:
        run = simulate(
            base,
            slug,
            participants=participants,
            concurrency=4,
            seed=seed,
            design_file=folder / f"{slug}.yaml",
        )
        return pool.submit(asyncio.run, run).result()


PICTURES = ["progress", "cells", "dropout", "rt", "spread", "catch", "held"]


def test_the_overview_and_a_studys_pictures_from_twenty_bots(
    page, server, experiments_dir, tmp_path
):
    """20 simulated participants and a straight-liner: the overview's line, every picture with
    its text equivalent, no axe-core violation, and a decision confirmed and counted at once."""
    base = server.url
    summary = bots(base, experiments_dir, "quality-test", 20, seed=7)
    assert summary["completed"] == 20, summary
    assert bots(base, experiments_dir, "assign-test", 5, seed=3)["completed"] == 5
    straight_liner(base, "quality-test", 7)  # misses the catch trial (its answer is 1)
    straight_liner(base, "quality-test", 1, answers=1)  # still in progress
    page.set_viewport_size({"width": 1280, "height": 800})
    page.goto(f"{base}/admin/login")
    check_screen(page, "dashboard login")
    log_in(page, base, TOKEN)
    wanting = page.locator("#overview-assign-test")  # a quota of 20 in each of 3 cells: 60
    wanting.locator('[data-name="bar"] svg.meter').wait_for(timeout=10_000)  # drawn by the page
    assert wanting.locator('[data-name="bar"]').inner_text().startswith("5/60")
    overview = page.locator("#overview-quality-test")  # no quota, no target: its count alone
    last = overview.locator('[data-name="last"]')  # drawn by the page from its first poll
    expect(last).to_have_text(re.compile(r"^20\d\d-\d\d-\d\d "), timeout=10_000)  # ISO, UTC
    assert overview.locator('[data-name="bar"]').inner_text().strip() == "21"
    assert overview.locator("svg.meter").count() == 0
    cells = page.locator('#overview-assign-test [data-name="cells"]').inner_text()
    assert "character=SD" in cells and "/20" in cells  # each cell against its quota of 20
    folder = shots(tmp_path)
    page.screenshot(path=str(folder / "dashboard-overview.png"))
    check_screen(page, "dashboard overview")

    section = page.locator("#experiment-quality-test")
    counts = section.locator("p.counts").inner_text()
    assert counts.startswith("21 completed ·"), counts  # it wants no number: none is said
    drawn = section.locator('[data-name="pictures"]')
    for name in PICTURES:
        picture = drawn.locator(f'[data-picture="{name}"]')
        assert picture.locator("figcaption").inner_text()
        assert picture.locator(".summary").inner_text()  # the text equivalent, read by all
        assert picture.locator("table.visually-hidden caption").count() == 1
    assert drawn.locator("svg.chart[aria-hidden=true]").count() == len(PICTURES)
    spread = drawn.locator('[data-picture="spread"] .summary').inner_text()
    # the straight-liner, and any bot whose four main ratings happened to be equal (the bots'
    # ratings are drawn at random: a few in a hundred give one rating four times)
    same = re.match(r"(\d+) sessions? of 21 gave the same rating on every trial \((.*)\)", spread)
    listed = re.findall(r"\d+", same.group(2)) if same else []
    assert "26" in listed and int(same.group(1)) == len(listed), spread
    caught = drawn.locator('[data-picture="catch"] .summary').inner_text()
    # (of 22 if the one in progress was shown the catch trial first, and answered it right)
    assert re.match(r"1 session of 2[12] failed at least one of 1 catch trial", caught), caught
    assert drawn.locator('[data-picture="progress"] .summary').inner_text().startswith("21 ")
    # The table's times are written as the "updated" time is: ISO, UTC, to the second.
    started = section.locator('[data-rows="participants"] tr.participant td:nth-child(5)').first
    assert re.fullmatch(r"\d{4}-\d\d-\d\d \d\d:\d\d:\d\d", started.inner_text())
    assert re.fullmatch(
        r"updated \d{4}-\d\d-\d\d \d\d:\d\d:\d\d UTC",
        section.locator('[data-name="updated"]').inner_text(),
    )
    section.screenshot(path=str(folder / "dashboard-study.png"))
    check_screen(page, "a study's dashboard")

    # A decision: confirmed beside its form, and the count above the table at once.
    excluded = section.locator('.counts [data-count="excluded"]')
    before = int(excluded.inner_text())
    kept = section.locator('[data-rows="participants"] tr.participant:not(.excluded)').first
    number = kept.get_attribute("data-participant")
    form = section.locator("form.decision")
    form.locator("input[name=participant]").fill(number)
    form.locator("input[name=reason]").fill("answers before the clip could be seen")
    form.locator("button[type=submit]").click()
    status = form.locator('[role="status"]')
    status.filter(has_text=f"Saved: participant {number} excluded.").wait_for(timeout=5_000)
    assert int(excluded.inner_text()) == before + 1
    assert section.locator(f'tr[data-participant="{number}"].excluded').count() == 1
    # A participant the study does not have: refused, said so, nothing counted.
    form.locator("input[name=participant]").fill("999")
    form.locator("input[name=reason]").fill("no such session")
    form.locator("button[type=submit]").click()
    status.filter(has_text="Not saved: ").wait_for(timeout=5_000)
    assert "no participant 999" in status.inner_text()
    assert int(excluded.inner_text()) == before + 1
    check_screen(page, "a study's dashboard after a decision")
