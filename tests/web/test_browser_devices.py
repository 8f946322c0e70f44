"""Any device, in Debian's Chromium: a phone (390 x 844, touch) and a desktop at 200 % zoom
keep the 7-point scale in one evenly spaced row; a touch screen is told to tap; a device the
design leaves out gets a page of its own and the refusal is stored with its reason; the slider
suggests no value before it is moved and says why Enter does nothing yet; clips are muted,
inline and started from the participant's gesture (iOS Safari's rules).

Screenshots go to $PERCEPTLAB_SCREENSHOTS (default: the test's tmp folder)."""

from __future__ import annotations

import io

import httpx
from helpers.browser import PHONE, context_page, play_and_wait, shots, wait_screen
from perceptlab.server.store.models import Participant, RefusedDevice, Response
from PIL import Image
from sqlalchemy import create_engine, select
from sqlalchemy.orm import Session

# A 1280 x 800 desktop window at 200 % zoom lays the page out in 640 x 400 CSS pixels.
ZOOM_200 = {"viewport": {"width": 640, "height": 400}, "device_scale_factor": 2}
# Records, for every play(), whether it ran inside a user gesture (transient activation).
GESTURES = """
window.__plays = [];
const play = HTMLMediaElement.prototype.play;
HTMLMediaElement.prototype.play = function () {
  window.__plays.push(navigator.userActivation.isActive);
  return play.call(this);
};
"""


def scale_boxes(page) -> list[dict]:
    return [button.bounding_box() for button in page.query_selector_all(".likert-point")]


def assert_one_even_row(boxes: list[dict], width: int, height: int | None = None) -> None:
    assert len(boxes) == 7
    tops = {round(box["y"]) for box in boxes}
    assert len(tops) == 1, f"the points wrap: tops {sorted(tops)}"
    widths = [box["width"] for box in boxes]
    assert max(widths) - min(widths) <= 1, f"uneven points: {widths}"
    gaps = [b["x"] - (a["x"] + a["width"]) for a, b in zip(boxes, boxes[1:], strict=False)]
    assert max(gaps) - min(gaps) <= 1, f"uneven gaps: {gaps}"
    assert boxes[0]["x"] >= 0 and boxes[-1]["x"] + boxes[-1]["width"] <= width
    if height is not None:  # on the screen, not below the fold
        assert all(0 <= box["y"] and box["y"] + box["height"] <= height for box in boxes)


def test_a_phone_session_by_touch_keeps_the_scale_in_one_row(browser, live_server, tmp_path):
    context, page, errors = context_page(browser, **PHONE)
    try:
        page.add_init_script(GESTURES)
        page.goto(f"{live_server.url}/e/people-test")
        wait_screen(page, "consent")
        page.tap("#consent-agree")
        wait_screen(page, "instructions")
        keys = page.inner_text("#keys-text")
        assert "tap the clip" in keys and "Press" not in keys
        page.screenshot(path=shots(tmp_path) / "phone-390-instructions.png", full_page=True)
        page.tap("#instructions-start")
        for index, value in enumerate([2, 6, 7]):
            page.wait_for_selector(f"body[data-trial='{index}'][data-phase='ready']")
            assert page.inner_text("#prompt") == "Tap the clip to play it"
            page.tap("#clip")
            page.wait_for_selector(f"body[data-trial='{index}'][data-phase='rating']")
            assert page.inner_text("#prompt").startswith("Rate the clip now. Tap a number")
            assert_one_even_row(scale_boxes(page), 390, 844)
            if index == 0:
                page.screenshot(path=shots(tmp_path) / "phone-390-scale.png", full_page=True)
            page.tap(f".likert-point[data-value='{value}']")
        wait_screen(page, "done")
        page.screenshot(path=shots(tmp_path) / "phone-390-end.png", full_page=True)
        # Each clip started from the tap (iOS plays only from a gesture), muted and inline.
        assert page.evaluate("window.__plays") == [True, True, True]
        video = page.query_selector("#clip")
        assert video.evaluate("v => v.muted && v.playsInline") is True
        assert video.get_attribute("playsinline") is not None
    finally:
        context.close()
    assert not errors, errors
    engine = create_engine(live_server.database_url)
    with Session(engine) as session:
        values = session.scalars(select(Response.value).order_by(Response.id)).all()
        device = session.scalar(select(Participant.device_class))
    engine.dispose()
    assert values == [2, 6, 7] and device == "touch"


def test_at_200_percent_zoom_the_scale_stays_one_row(browser, live_server, tmp_path):
    context, page, errors = context_page(browser, **ZOOM_200)
    try:
        page.add_init_script(GESTURES)
        page.goto(f"{live_server.url}/e/people-test")
        wait_screen(page, "consent")
        page.keyboard.press("Enter")
        wait_screen(page, "instructions")
        assert "press <kbd>" in page.inner_html("#keys-text") and "tap" not in page.inner_text(
            "main"
        )
        page.keyboard.press("Enter")
        play_and_wait(page, 0)
        assert page.inner_text("#prompt").startswith("Rate the clip now. Press a key from 1 to 7")
        assert_one_even_row(scale_boxes(page), 640, 400)  # scrolled into view as rating opens
        page.screenshot(path=shots(tmp_path) / "zoom-200-scale.png", full_page=True)
        page.screenshot(path=shots(tmp_path) / "zoom-200-screen.png")  # what the window shows
        page.keyboard.press("4")
        page.wait_for_selector("body[data-trial='1'][data-phase='ready']")
        assert page.evaluate("window.__plays") == [True]  # the key press is the gesture
    finally:
        context.close()
    assert not errors, errors


def test_a_device_the_design_leaves_out_gets_a_page_and_the_reason_is_stored(browser, live_server):
    context, page, errors = context_page(browser, **PHONE)
    try:
        page.goto(f"{live_server.url}/e/people-panel?PROLIFIC_PID=phone1&STUDY_ID=s")
        wait_screen(page, "device")
        text = page.inner_text("#screen-device")
        assert "a computer with a keyboard" in text and "Nothing about you was stored" in text
        page.wait_for_function(
            "() => performance.getEntriesByType('resource')"
            ".some((entry) => entry.name.endsWith('/device-refusals'))"
        )
    finally:
        context.close()
    assert not errors, errors
    engine = create_engine(live_server.database_url)
    with Session(engine) as session:
        (refused,) = session.scalars(select(RefusedDevice)).all()
        assert session.scalar(select(Participant.id)) is None
    engine.dispose()
    assert (refused.experiment, refused.device_class) == ("people-panel", "touch")
    assert refused.reason == "this study is taken on desktop devices, not touch"
    # The server refuses such a start too, whatever a page does.
    body = {"client_id": "x", "panel": {"PROLIFIC_PID": "p2"}, "device_class": "touch"}
    reply = httpx.post(f"{live_server.url}/api/e/people-panel/participants", json=body)
    assert reply.status_code == 403 and "desktop" in reply.json()["detail"][0]["msg"]


def accent_pixels(png: bytes) -> int:
    """Pixels of the accent blue (#2357c6, the thumb), give or take antialiasing."""
    image = Image.open(io.BytesIO(png)).convert("RGB")
    return sum(
        1
        for r, g, b in image.getdata()
        if abs(r - 0x23) < 40 and abs(g - 0x57) < 40 and abs(b - 0xC6) < 40
    )


def test_the_slider_suggests_nothing_before_it_moves_and_says_why_enter_waits(
    page, live_server, tmp_path
):
    page.goto(f"{live_server.url}/e/slider-test")
    wait_screen(page, "consent")
    page.keyboard.press("Enter")
    wait_screen(page, "instructions")
    page.keyboard.press("Enter")
    play_and_wait(page, 0)
    slider = page.query_selector(".slider")
    before = slider.screenshot(path=shots(tmp_path) / "slider-unmoved.png")
    assert accent_pixels(before) == 0  # no thumb and no fill at the midpoint
    assert page.is_hidden("#notice")
    page.keyboard.press("Enter")
    assert page.get_attribute("body", "data-phase") == "rating"  # not answered
    assert page.inner_text("#notice") == (
        "Move the slider first (with the arrow keys or the mouse), then press Enter."
    )
    page.keyboard.press("ArrowRight")
    after = slider.screenshot(path=shots(tmp_path) / "slider-moved.png")
    assert accent_pixels(after) > 50  # the thumb shows once moved
    page.keyboard.press("Enter")
    page.wait_for_selector("body[data-trial='1'][data-phase='ready']")
