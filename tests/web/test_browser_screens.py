"""The details of the participant's screens, in Debian's Chromium: a phone reads no key names
(no "(Enter)", "Space", "press"); the slider takes Home, End, Page Up and Page Down and its "move
first" notice goes once it moves; at 200 % zoom (640 x 400 CSS pixels) the counter, the clip and
the scale are all in the window, before and after the clip plays; a choice trial shows a still
to click, not a black box; the end screen says "stored" once; every page links an icon that is
served.

Screenshots (phone-trial.png, zoom-trial.png, ...) go to $PERCEPTLAB_SCREENSHOTS (default: the
test's tmp folder)."""

from __future__ import annotations

import io

import httpx
from helpers.browser import PHONE, check_screen, context_page, session_state, shots, wait_screen
from PIL import Image, ImageStat

ZOOM_200 = {"viewport": {"width": 640, "height": 400}, "device_scale_factor": 2}
# What a key-press wording looks like; none of it may show on a touch screen.
KEY_WORDS = ["(Enter)", "Enter", "Space", "Press", "press", "key"]


def visible_words(page) -> str:
    """The text a person sees on the page now (hidden parts left out)."""
    return page.inner_text("main")


def assert_no_key_words(page, where: str) -> None:
    text = visible_words(page)
    found = [word for word in KEY_WORDS if word in text]
    assert found == [], f"{where}: {found} in {text!r}"


def box(page, selector: str) -> dict:
    found = page.query_selector(selector).bounding_box()
    assert found is not None, f"{selector} is not rendered"
    return found


def assert_in_window(page, selector: str, width: int, height: int) -> None:
    """The element is whole inside the window (as scrolled now), not cut at an edge."""
    got = box(page, selector)
    inside = (
        got["x"] >= 0
        and got["y"] >= 0
        and got["x"] + got["width"] <= width + 0.5
        and got["y"] + got["height"] <= height + 0.5
    )
    assert inside, f"{selector} at {got} is not inside {width} x {height}"


def test_a_phone_reads_taps_on_every_screen_and_no_key(browser, live_server, tmp_path):
    context, page, errors = context_page(browser, **PHONE)
    try:
        page.goto(f"{live_server.url}/e/demo")  # two practice trials, then the interlude
        wait_screen(page, "consent")
        assert page.inner_text("#consent-agree") == "I agree and want to take part"
        assert_no_key_words(page, "consent")
        page.tap("#consent-agree")
        wait_screen(page, "instructions")
        assert page.inner_text("#instructions-start") == "Start"
        assert "tap the clip" in page.inner_text("#keys-text")
        page.tap("#instructions-start")
        for index in (0, 1):
            page.wait_for_selector(f"body[data-trial='{index}'][data-phase='ready']")
            assert_no_key_words(page, f"trial {index}, ready")
            page.tap("#clip")
            page.wait_for_selector(f"body[data-trial='{index}'][data-phase='rating']")
            assert_no_key_words(page, f"trial {index}, rating")
            assert_in_window(page, "#progress", 390, 844)
            assert_in_window(page, "#clip", 390, 844)
            assert_in_window(page, ".likert-point[data-value='7']", 390, 844)
            if index == 0:
                page.screenshot(path=shots(tmp_path) / "phone-trial.png")
            page.tap(".likert-point[data-value='5']")
        wait_screen(page, "interlude")
        assert page.inner_text("#interlude-continue") == "Continue"
        page.tap("#interlude-continue")
        page.wait_for_selector("body[data-trial='2'][data-phase='ready']")
        page.tap("#withdraw-open")
        wait_screen(page, "withdraw")
        assert page.inner_text("#withdraw-cancel") == "No, go on with the study"
        assert_no_key_words(page, "withdraw dialog")
        check_screen(page, "withdraw dialog on a phone")
    finally:
        context.close()
    assert not errors, errors


def test_a_desktop_names_the_key_on_each_button(page, live_server):
    page.goto(f"{live_server.url}/e/people-test")
    wait_screen(page, "consent")
    assert page.inner_text("#consent-agree") == "I agree and want to take part (Enter)"
    page.keyboard.press("Enter")
    wait_screen(page, "instructions")
    assert page.inner_text("#instructions-start") == "Start (Enter)"


def test_the_slider_takes_home_end_and_page_keys_and_its_notice_goes_when_it_moves(
    page, live_server
):
    page.goto(f"{live_server.url}/e/slider-test")
    wait_screen(page, "consent")
    page.keyboard.press("Enter")
    wait_screen(page, "instructions")
    page.keyboard.press("Enter")
    page.wait_for_selector("body[data-trial='0'][data-phase='ready']")
    page.keyboard.press("Space")
    page.wait_for_selector("body[data-trial='0'][data-phase='rating']")
    page.keyboard.press("Enter")  # not moved yet: the notice
    assert page.is_visible("#notice")
    page.keyboard.press("End")
    assert page.is_hidden("#notice")  # the move took it away
    value = lambda: page.input_value(".slider")  # noqa: E731
    assert value() == "100" and page.inner_text(".slider-value") == "100"
    # WAI-ARIA's slider: Home the minimum, End the maximum, Page Up / Down a big step (ten).
    for key, expected in [("PageDown", "90"), ("Home", "0"), ("PageUp", "10"), ("PageUp", "20")]:
        page.keyboard.press(key)
        assert value() == expected, key
    page.keyboard.press("Enter")
    page.wait_for_selector("body[data-trial='1'][data-phase='ready']")

    # The same notice, and the mouse moving the slider takes it away too.
    page.keyboard.press("Space")
    page.wait_for_selector("body[data-trial='1'][data-phase='rating']")
    page.click("#rating-widget button.primary")
    assert page.is_visible("#notice")
    slider = box(page, ".slider")
    page.mouse.click(slider["x"] + slider["width"] * 0.75, slider["y"] + slider["height"] / 2)
    assert page.is_hidden("#notice")
    moved = int(value())
    assert 60 <= moved <= 90, moved
    page.keyboard.press("Enter")
    page.wait_for_selector("body[data-trial='2'][data-phase='ready']")
    state = session_state(page, live_server, "slider-test")
    assert state["next_index"] == 2  # both answers stored


def test_at_200_percent_zoom_the_counter_the_clip_and_the_scale_fit_the_window(
    browser, live_server, tmp_path
):
    context, page, errors = context_page(browser, **ZOOM_200)
    try:
        page.goto(f"{live_server.url}/e/demo")
        wait_screen(page, "consent")
        page.keyboard.press("Enter")
        wait_screen(page, "instructions")
        page.keyboard.press("Enter")
        page.wait_for_selector("body[data-trial='0'][data-phase='ready']")
        assert page.inner_text("#progress") == "Practice trial 1 of 2"
        for selector in ("#progress", "#clip"):
            assert_in_window(page, selector, 640, 400)
        assert box(page, "#clip")["height"] >= 80  # scaled down, not gone
        page.keyboard.press("Space")
        page.wait_for_selector("body[data-trial='0'][data-phase='rating']")
        for selector in ("#progress", "#clip", "#question", ".likert-points", ".likert-anchors"):
            assert_in_window(page, selector, 640, 400)
        assert page.evaluate("window.scrollY") == 0
        page.screenshot(path=shots(tmp_path) / "zoom-trial.png")
        check_screen(page, "trial at 200 % zoom")
        page.keyboard.press("4")
        page.wait_for_selector("body[data-trial='1'][data-phase='ready']")

        # A choice trial: both answer buttons too.
        page.goto(f"{live_server.url}/e/choice-page")
        wait_screen(page, "consent")
        page.keyboard.press("Enter")
        wait_screen(page, "instructions")
        page.keyboard.press("Enter")
        page.wait_for_selector("body[data-trial='0'][data-phase='ready']")
        page.keyboard.press("Space")
        page.wait_for_selector("body[data-trial='0'][data-phase='answering']")
        for selector in ("#progress", "#clip", "#choose-1", "#choose-2"):
            assert_in_window(page, selector, 640, 400)
        page.screenshot(path=shots(tmp_path) / "zoom-choice.png")
    finally:
        context.close()
    assert not errors, errors


def spread(png: bytes) -> float:
    """The standard deviation of the picture's grey levels: 0 for a blank (black) box."""
    return ImageStat.Stat(Image.open(io.BytesIO(png)).convert("L")).stddev[0]


def test_a_choice_trial_shows_a_still_to_click_before_it_plays(page, live_server, tmp_path):
    page.goto(f"{live_server.url}/e/choice-page")
    wait_screen(page, "consent")
    page.keyboard.press("Enter")
    wait_screen(page, "instructions")
    page.keyboard.press("Enter")
    page.wait_for_selector("body[data-trial='0'][data-phase='ready']")
    assert "click the picture" in page.inner_text("#prompt")
    assert page.evaluate("getComputedStyle(document.getElementById('clip')).visibility") == (
        "visible"
    )
    assert page.evaluate("document.getElementById('clip').currentTime") == 0
    # No label: neither clip is playing yet.
    assert page.evaluate(
        "getComputedStyle(document.getElementById('clip-label-1')).visibility"
    ) == ("hidden")
    stage = page.query_selector("#stage").screenshot(path=shots(tmp_path) / "choice-still.png")
    assert spread(stage) > 5, "the stage is a blank box"
    page.click("#clip")  # the still is what is clicked
    page.wait_for_selector("body[data-trial='0'][data-phase='answering']")
    page.click("#choose-1")
    page.wait_for_selector("body[data-trial='1'][data-phase='ready']")
    assert page.evaluate("getComputedStyle(document.getElementById('clip')).visibility") == (
        "visible"
    )


def test_the_end_screen_says_it_once_and_every_page_has_its_icon(page, live_server):
    page.goto(f"{live_server.url}/e/people-test")
    wait_screen(page, "consent")
    page.keyboard.press("Enter")
    wait_screen(page, "instructions")
    page.keyboard.press("Enter")
    for index in range(3):
        page.wait_for_selector(f"body[data-trial='{index}'][data-phase='ready']")
        page.keyboard.press("Space")
        page.wait_for_selector(f"body[data-trial='{index}'][data-phase='rating']")
        page.keyboard.press("3")
    wait_screen(page, "done")
    end = page.inner_text("#screen-end")
    assert end.count("stored") == 1 and end.count("Thank you") == 1, end
    icon = page.get_attribute("link[rel='icon']", "href")
    assert icon == "/favicon.ico"
    fetched = page.evaluate(
        "(href) => fetch(href).then(async (r) => [r.status, r.headers.get('content-type'),"
        " (await r.text()).slice(0, 4)])",
        icon,
    )
    assert fetched == [200, "image/svg+xml", "<svg"]
    for path in ("/e/no-such-study", "/admin", "/"):
        page.goto(f"{live_server.url}{path}")
        assert page.get_attribute("link[rel='icon']", "href") == icon, path
    assert httpx.get(f"{live_server.url}/favicon.ico").status_code == 200
