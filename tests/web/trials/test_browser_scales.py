"""Two scales in one trial (`scales:`), in Debian's Chromium, by keyboard alone: both shown
once the clip has ended, each a labelled group, Tab between them, Enter answering once both
have a value; the export has each scale in its own column."""

from __future__ import annotations

import csv
import io
import json

from helpers.browser import check_screen, play_and_wait, wait_screen

FOCUSED_SCALE = "document.activeElement.closest('.scale-group')?.dataset.scale ?? null"


def test_a_two_scale_session_by_keyboard_exports_each_scale_in_its_column(page, live_server):
    page.goto(f"{live_server.url}/e/two-scales")
    wait_screen(page, "consent")
    page.keyboard.press("Enter")
    wait_screen(page, "instructions")
    assert page.inner_text("#keys-text") == (
        "On each trial press Space to play the clip, then rate it on each scale "
        "(Tab goes to the next) and send the ratings with Enter."
    )
    page.keyboard.press("Enter")
    wait_screen(page, "trial")
    page.wait_for_selector("body[data-trial='0'][data-phase='ready']")
    # Before the clip has ended a digit rates nothing.
    page.keyboard.press("5")
    assert page.get_attribute("body", "data-phase") == "ready"
    play_and_wait(page, 0)
    groups = page.eval_on_selector_all(
        ".scale-group",
        """groups => groups.map(g => [g.dataset.scale, g.getAttribute('role'),
            document.getElementById(g.getAttribute('aria-labelledby')).textContent])""",
    )
    assert groups == [
        ["natural", "group", "How natural did the motion look?"],
        ["genuine", "group", "How genuine did the smile look?"],
    ]
    assert page.is_hidden("#question")  # each scale's own question names its group
    assert page.evaluate(FOCUSED_SCALE) == "natural"  # the first scale has the keyboard
    check_screen(page, "trial, two scales")
    # Enter before every scale has a value says what is missing and sends nothing.
    page.keyboard.press("Enter")
    assert page.get_attribute("body", "data-phase") == "rating"
    assert "How genuine did the smile look?" in page.inner_text("#notice")
    page.keyboard.press("3")
    assert page.get_attribute("#rating-widget [data-value='3']", "aria-checked") == "true"
    page.keyboard.press("Tab")
    assert page.evaluate(FOCUSED_SCALE) == "genuine"
    for _ in range(3):
        page.keyboard.press("ArrowRight")  # from the middle, 50: 53
    assert page.inner_text(".slider-value") == "53"
    page.keyboard.press("Shift+Tab")  # back to the Likert row: one Tab stop, the point chosen
    assert page.evaluate("document.activeElement.dataset.value") == "3"
    page.keyboard.press("4")  # a second thought: 4, and only 4, is checked
    checked = page.eval_on_selector_all(
        "[data-scale='natural'] [aria-checked='true']", "els => els.map(e => e.dataset.value)"
    )
    assert checked == ["4"]
    check_screen(page, "trial, two scales answered")
    page.keyboard.press("Enter")

    play_and_wait(page, 1)
    assert page.evaluate(FOCUSED_SCALE) == "natural"
    assert page.inner_text(".slider-value") == ""  # the slider starts unmoved on each trial
    page.keyboard.press("Tab")
    page.keyboard.press("Shift+ArrowLeft")  # a step of 10 from the middle: 40
    page.keyboard.press("Shift+Tab")
    page.keyboard.press("7")
    page.keyboard.press("Enter")
    wait_screen(page, "done")

    exported = live_server.cli("export", "two-scales", "--format", "csv")
    assert exported.returncode == 0, exported.stderr
    rows = list(csv.DictReader(io.StringIO(exported.stdout)))
    assert [(r["stimulus"], r["response"], r["natural"], r["genuine"]) for r in rows] == [
        ("s-model", "4", "4", "53"),
        ("s-linear", "7", "7", "40"),
    ]
    header = exported.stdout.splitlines()[0].split(",")
    assert header[header.index("response") :][:4] == ["response", "natural", "genuine", "rt_ms"]
    as_json = json.loads(live_server.cli("export", "two-scales", "--format", "json").stdout)
    assert [(r["natural"], r["genuine"]) for r in as_json["rows"]] == [(4, 53), (7, 40)]
