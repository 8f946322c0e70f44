"""Calibration in Chromium: the card is matched with the keyboard, the screen is stored, and
clips are shown at the design's physical width."""

from __future__ import annotations

import pytest
from helpers.browser import rate_likert, wait_screen
from perceptlab.server.store.db import make_engine, make_sessionmaker
from perceptlab.server.store.models import Participant
from sqlalchemy import select


def test_card_matching_by_keyboard_sets_the_physical_clip_width(page, live_server):
    page.goto(f"{live_server.url}/e/calibration-test")
    wait_screen(page, "consent")
    page.keyboard.press("Enter")
    wait_screen(page, "calibration")
    for _ in range(3):
        page.keyboard.press("Shift+ArrowRight")  # +10 px each
    page.keyboard.press("ArrowLeft")
    page.keyboard.press("ArrowLeft")
    card = page.eval_on_selector("#card", "element => element.getBoundingClientRect().width")
    assert card == pytest.approx(324 + 30 - 2)
    page.keyboard.press("Enter")
    wait_screen(page, "instructions")
    page.keyboard.press("Enter")
    page.wait_for_selector("body[data-trial='0'][data-phase='ready']")
    width = page.eval_on_selector("#clip", "video => video.getBoundingClientRect().width")
    assert width == pytest.approx(10 * 352 / 8.56, abs=0.5)  # 10 cm at 41.1 px per cm
    rate_likert(page, 0, 2)
    rate_likert(page, 1, 6)
    wait_screen(page, "done")
    with make_sessionmaker(make_engine(live_server.database_url))() as session:
        [calibration] = session.scalars(select(Participant.calibration))
    assert calibration["px_per_cm"] == pytest.approx(352 / 8.56)
    assert calibration["screen_width"] > 0 and calibration["device_pixel_ratio"] > 0
    assert "Chrome" in calibration["browser"]
