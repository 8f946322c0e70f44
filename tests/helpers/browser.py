"""Debian's Chromium, headless, driven by Playwright (never a downloaded browser), and the steps
a participant takes in it: wait for a screen, play a clip, rate it; axe-core's check of a
screen; the session behind a page."""

from __future__ import annotations

import os
from datetime import datetime
from pathlib import Path

import httpx
import pytest

from helpers.paths import ROOT

CHROMIUM = Path("/usr/bin/chromium")
FLAGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
    "--autoplay-policy=no-user-gesture-required",
]
PHONE = {
    "viewport": {"width": 390, "height": 844},
    "device_scale_factor": 3,
    "is_mobile": True,
    "has_touch": True,
}
# axe-core's own file (the npm package, pinned in package.json; `make node-deps` runs npm ci).
AXE = ROOT / "node_modules" / "axe-core" / "axe.min.js"
TAGS = ["wcag2a", "wcag2aa", "wcag21a", "wcag21aa"]


def context_page(browser, **options):
    """A new context and page with these options, and the list its JavaScript errors go to."""
    context = browser.new_context(**options)
    page = context.new_page()
    page.set_default_timeout(20_000)
    errors: list[str] = []
    page.on("pageerror", lambda error: errors.append(str(error)))
    return context, page, errors


def shots(tmp_path: Path) -> Path:
    """Where screenshots go: $PERCEPTLAB_SCREENSHOTS, or else the test's tmp folder."""
    folder = Path(os.environ.get("PERCEPTLAB_SCREENSHOTS", tmp_path))
    folder.mkdir(parents=True, exist_ok=True)
    return folder


def wait_screen(page, screen: str) -> None:
    page.wait_for_selector(f"body[data-screen='{screen}']")


def play_and_wait(page, index: int) -> None:
    """Space plays the clip once it is loaded; rating opens when it has ended."""
    page.wait_for_selector(f"body[data-trial='{index}'][data-phase='ready']")
    page.keyboard.press("Space")
    page.wait_for_selector(f"body[data-trial='{index}'][data-phase='rating']")


def rate_likert(page, index: int, value: int) -> None:
    play_and_wait(page, index)
    page.keyboard.press(str(value))


def session_state(page, server, slug: str) -> dict:
    """The session as the server has it (its token is in the page's storage)."""
    token = page.evaluate(
        """(slug) => Object.keys(localStorage)
            .filter((key) => key.startsWith(`perceptlab.${slug}.token.`))
            .map((key) => localStorage.getItem(key))[0]""",
        slug,
    )
    return httpx.get(f"{server.url}/api/participants/{token}").json()


def epoch_ms(text: str) -> float:
    """An ISO-8601 time the page stamped (shown_at, rating_enabled_at, ...) in ms since 1970."""
    return datetime.fromisoformat(text.replace("Z", "+00:00")).timestamp() * 1000


def inject_axe(page) -> None:
    """axe-core's own file, run in the page (through the debugging protocol, so the page's
    Content-Security-Policy, which allows no inline script, stays as it is)."""
    page.evaluate(AXE.read_text(encoding="utf-8"))


def check_screen(page, label: str) -> None:
    """Every WCAG 2.1 A/AA violation on the page as it is now, named by the screen."""
    if not AXE.exists():
        pytest.skip(f"axe-core is not installed at {AXE} (make node-deps runs npm ci)")
    if not page.evaluate("typeof window.axe !== 'undefined'"):
        inject_axe(page)
    result = page.evaluate(
        "(tags) => axe.run(document, {runOnly: {type: 'tag', values: tags}})", TAGS
    )
    found = [
        f"{item['id']}: {item['help']} ({[node['target'] for node in item['nodes']]})"
        for item in result["violations"]
    ]
    assert found == [], f"{label}: {found}"
