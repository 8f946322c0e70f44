"""Whole sessions in Debian's Chromium, headless, driven by Playwright with the keyboard alone.

The server is `perceptlab serve` in a subprocess; the clips are real H.264 files; the check at the
end is the exported CSV, row by row, against the keys that were pressed.
"""

from __future__ import annotations

import csv
import io
import random

from helpers.browser import epoch_ms, play_and_wait, rate_likert, wait_screen
from perceptlab.server.schemas import ResponseCreate


def test_a_whole_demo_session_by_keyboard_with_a_reload_exports_what_was_pressed(page, live_server):
    page.goto(f"{live_server.url}/e/demo")
    wait_screen(page, "consent")
    assert "demo study" in page.inner_text("#screen-consent")
    page.keyboard.press("Enter")
    wait_screen(page, "instructions")
    page.keyboard.press("Enter")
    rng = random.Random(7)
    pressed: dict[int, int] = {}
    for index in range(20):
        if index == 2:  # after the practice, an interlude screen
            wait_screen(page, "interlude")
            page.keyboard.press("Enter")
        if index == 9:  # reload in the middle: the session resumes at the first unanswered trial
            page.wait_for_selector("body[data-outbox='0']")
            page.reload()
            wait_screen(page, "trial")
            assert page.get_attribute("body", "data-trial") == "9"
        wait_screen(page, "trial")
        expected = f"Practice trial {index + 1} of 2" if index < 2 else f"Trial {index - 1} of 18"
        assert page.inner_text("#progress") == expected
        # Before the clip has ended, a digit does nothing.
        page.wait_for_selector(f"body[data-trial='{index}'][data-phase='ready']")
        page.keyboard.press("5")
        assert page.get_attribute("body", "data-phase") == "ready"
        pressed[index] = rng.randint(1, 7)
        rate_likert(page, index, pressed[index])
    wait_screen(page, "done")
    assert page.inner_text("#completion-code") == "DEMO2026"

    exported = live_server.cli("export", "demo", "--format", "csv")
    assert exported.returncode == 0, exported.stderr
    rows = list(csv.DictReader(io.StringIO(exported.stdout)))
    assert [int(row["trial"]) for row in rows] == list(range(20))
    assert [int(float(row["response"])) for row in rows] == [pressed[i] for i in range(20)]
    assert [row["practice"] for row in rows] == ["true"] * 2 + ["false"] * 18
    assert len({row["participant"] for row in rows}) == 1
    for row in rows:
        assert row["plays"] == "1"
        # Clips last about 1.2 s; rt runs from the clip's end to the key press.
        assert 0 <= float(row["rt_ms"]) < 10_000
        assert row["shown_at"] <= row["rating_enabled_at"] <= row["responded_at"]
        assert row["received_at"].endswith("Z")
        # Measured in the page: key press to the first frame (the clip was preloaded). How long
        # that takes depends on the machine and its load, so the bound is the trial's own clock,
        # not a fixed second: the press and the first frame fall between the clip being ready
        # to play (shown_at) and its end opening the rating (rating_enabled_at).
        ready_to_rating = epoch_ms(row["rating_enabled_at"]) - epoch_ms(row["shown_at"])
        assert 0 <= float(row["play_delay_ms"]) < ready_to_rating
        assert int(row["dropped_frames"]) >= 0
    main = [row for row in rows if row["practice"] == "false"]
    assert sorted(r["stimulus"] for r in main) == sorted(
        f"{p}-{d}-{e}" for p in ("model", "linear", "ease") for d in ("9", "13") for e in (1, 2, 3)
    )
    assert all(row["stimulus"].startswith(row["profile"] + "-" + row["duration"]) for row in main)


def test_a_slider_session_by_keyboard_with_replays_and_escaped_consent(page, live_server):
    page.goto(f"{live_server.url}/e/slider-test")
    wait_screen(page, "consent")
    # The consent's HTML is shown as text, not interpreted.
    assert "<b>HTML</b>" in page.inner_text("#screen-consent")
    page.keyboard.press("Enter")
    wait_screen(page, "instructions")
    page.keyboard.press("Enter")
    expected = []
    for index in range(4):
        play_and_wait(page, index)
        page.keyboard.press("Enter")  # no movement yet: Enter must not answer
        assert page.get_attribute("body", "data-phase") == "rating"
        if index == 0:  # replays are allowed in this design
            page.keyboard.press("Space")
            page.wait_for_selector("body[data-trial='0'][data-phase='rating']")
        for _ in range(index + 1):
            page.keyboard.press("Shift+ArrowRight")  # +10
        page.keyboard.press("ArrowLeft")  # -1
        expected.append(50 + 10 * (index + 1) - 1)
        page.keyboard.press("Enter")
    wait_screen(page, "done")
    rows = list(csv.DictReader(io.StringIO(live_server.cli("export", "slider-test").stdout)))
    assert [float(row["response"]) for row in rows] == expected
    assert [int(row["plays"]) for row in rows] == [2, 1, 1, 1]
    assert len({row["group"] for row in rows}) == 1  # one between level per participant


def test_the_trial_type_declares_the_response_body_the_api_takes(page, live_server):
    """trial.js declares the data a trial records; with the idempotency key the session adds
    and the events the outbox lets it carry, that is the response body the API accepts, field
    for field."""
    page.goto(f"{live_server.url}/e/demo")
    wait_screen(page, "consent")
    declared = page.evaluate("import('/static/trials/trial.js').then((trial) => trial.info)")
    assert declared["name"] == "rate-clip"
    carried = {"idempotency_key", "events"}
    assert {*declared["data"], *carried} == set(ResponseCreate.model_fields)
