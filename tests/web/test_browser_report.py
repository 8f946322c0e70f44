"""The dashboard's report and a participant's page in Chromium, from 20 simulated participants:
the figures on the scale's range, the page reached from the participant's row of the
dashboard, and no axe-core violation on either (screenshots at 1280 x 800)."""

from __future__ import annotations

import asyncio
from concurrent.futures import ThreadPoolExecutor

import pytest
from helpers.browser import check_screen, shots
from helpers.servers import LiveServer
from perceptlab.server.planning.bots import simulate

TOKEN = "t0ken-for-the-browser-report"
MAIN_TRIALS = 18  # the demo's: 3 profiles x 2 durations x 3 exemplars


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


def bots(base: str, folder, participants: int) -> dict:
    """`simulate`'s run of the demo in a thread of its own (Playwright's loop holds this one)."""
    run = simulate(
        base,
        "demo",
        participants=participants,
        concurrency=4,
        seed=11,
        design_file=folder / "demo.yaml",
    )
    with ThreadPoolExecutor(1) as pool:
        return pool.submit(asyncio.run, run).result()


def test_the_report_and_a_participants_page_from_twenty_bots(
    page, server, experiments_dir, tmp_path
):
    base = server.url
    assert bots(base, experiments_dir, 20)["completed"] == 20
    page.set_viewport_size({"width": 1280, "height": 800})
    page.goto(f"{base}/admin/login")
    page.fill("input[name=token]", TOKEN)
    page.click("button[type=submit]")
    page.wait_for_url(f"{base}/admin")
    folder = shots(tmp_path)

    page.goto(f"{base}/admin/e/demo/report")
    figures = page.locator("figure svg")
    assert figures.count() >= 3  # profile, duration, their interaction
    assert set(figures.evaluate_all("(all) => all.map((s) => s.dataset.range)")) == {"1 7"}
    dots = page.locator("figure svg g.participants circle")
    assert dots.count() >= 20 * 3  # each bot's mean per profile at least
    assert page.locator("main h1").inner_text() == "How natural is this blink?"
    fonts = page.evaluate(
        """() => [...new Set([...document.querySelectorAll('main *')]
            .filter((e) => e.childNodes.length && e.tagName !== 'svg')
            .map((e) => getComputedStyle(e).fontFamily))]"""
    )
    assert len(fonts) == 1, fonts  # one font: the headline bullets are not serif
    page.screenshot(path=str(folder / "report.png"))
    page.locator("h2", has_text="Figures").scroll_into_view_if_needed()
    page.screenshot(path=str(folder / "report-figures.png"))
    check_screen(page, "report")

    page.goto(f"{base}/admin")
    link = page.locator("#experiment-demo tr.participant td a").first
    link.wait_for(timeout=10_000)  # the rows are drawn by the page
    number = link.inner_text()
    link.click()
    page.wait_for_url(f"{base}/admin/e/demo/participants/{number}")
    assert page.locator("h1").inner_text().startswith(f"Participant {number}")
    plot = page.locator("figure svg")
    assert plot.get_attribute("data-range") == "1 7"
    assert plot.locator("g.trials circle").count() == MAIN_TRIALS
    assert page.locator("table.trials tbody tr").count() == MAIN_TRIALS + 2  # and 2 practice
    assert "simulated" in page.locator("#flags").inner_text()  # a bot says so
    page.screenshot(path=str(folder / "participant.png"))
    page.screenshot(path=str(folder / "participant-full.png"), full_page=True)
    check_screen(page, "participant page")
