"""Accessibility, in Debian's Chromium: axe-core (the npm package, pinned in package.json and
injected from node_modules, never fetched) finds 0 WCAG 2.1 A/AA violations on every screen a
participant can meet; the focus ring has at least 3:1 contrast; the scale is a labelled radio
group; and a screen reader hears "clip playing", "rate now" and "answer stored"."""

from __future__ import annotations

import re

import pytest
from helpers.browser import (
    AXE,
    TAGS,
    check_screen,
    inject_axe,
    play_and_wait,
    rate_likert,
    wait_screen,
)
from helpers.taking_part import finish_on_panel


@pytest.fixture
def axe(page):
    if not AXE.exists():
        pytest.skip(f"axe-core is not installed at {AXE} (make node-deps runs npm ci)")
    return lambda label: check_screen(page, label)


def test_every_screen_of_a_session_has_no_violations(page, live_server, axe):
    page.goto(f"{live_server.url}/e/people-test")
    wait_screen(page, "consent")
    axe("consent")
    page.keyboard.press("Enter")
    wait_screen(page, "instructions")
    axe("instructions")
    page.keyboard.press("Enter")
    page.wait_for_selector("body[data-trial='0'][data-phase='ready']")
    axe("trial, ready")
    play_and_wait(page, 0)
    axe("trial, rating")
    # By keyboard alone: Tab past the seven points to "Stop and withdraw", Enter opens it.
    for _ in range(8):
        page.keyboard.press("Tab")
    assert page.evaluate("document.activeElement.id") == "withdraw-open"
    page.keyboard.press("Enter")
    wait_screen(page, "withdraw")
    axe("withdraw, asked")
    page.keyboard.press("Enter")  # go on: the clip has played, so its rating opens again at once
    page.wait_for_selector("body[data-trial='0'][data-phase='rating']")
    page.keyboard.press("3")
    for index in (1, 2):
        rate_likert(page, index, 3)
    wait_screen(page, "done")
    axe("end")
    page.focus("#copy-code")
    axe("end, focus on copy")


def test_the_other_screens_have_no_violations(page, live_server, axe):
    page.goto(f"{live_server.url}/e/people-test")
    wait_screen(page, "consent")
    page.click("#consent-decline")
    wait_screen(page, "declined")
    axe("declined")

    page.goto(f"{live_server.url}/e/demo")  # two practice trials, then the interlude
    wait_screen(page, "consent")
    page.keyboard.press("Enter")
    wait_screen(page, "instructions")
    page.keyboard.press("Enter")
    rate_likert(page, 0, 4)
    rate_likert(page, 1, 4)
    wait_screen(page, "interlude")
    axe("interlude")
    page.keyboard.press("Enter")
    page.wait_for_selector("body[data-trial='2'][data-phase='ready']")
    page.click("#withdraw-open")
    page.click("#withdraw-confirm")
    wait_screen(page, "withdrawn")
    axe("withdrawn")

    page.goto(f"{live_server.url}/e/slider-test")
    wait_screen(page, "consent")
    page.keyboard.press("Enter")
    wait_screen(page, "instructions")
    page.keyboard.press("Enter")
    play_and_wait(page, 0)
    axe("slider, rating")
    page.keyboard.press("Enter")  # before a move: the message
    axe("slider, message")

    page.goto(f"{live_server.url}/e/calibration-test")
    wait_screen(page, "consent")
    page.keyboard.press("Enter")
    wait_screen(page, "calibration")
    axe("calibration")

    page.goto(f"{live_server.url}/e/mturk-test?assignmentId=ASSIGNMENT_ID_NOT_AVAILABLE")
    wait_screen(page, "preview")
    axe("panel preview")

    page.goto(f"{live_server.url}/e/prolific-test")  # a panel study opened without its id
    wait_screen(page, "closed")  # said at once, before the consent
    axe("refused start")

    for path, label in [("/e/no-such-study", "unknown study"), ("/nothing", "unknown page")]:
        page.goto(f"{live_server.url}{path}")
        wait_screen(page, "problem")
        axe(label)

    finish_on_panel(live_server, "a11d0e000000000000000000")
    page.goto(f"{live_server.url}/e/prolific-test?PROLIFIC_PID=a11d0e000000000000000000")
    wait_screen(page, "finished")
    axe("finished, back at the link")


def test_the_page_for_a_device_left_out_has_no_violations(browser, live_server):
    if not AXE.exists():
        pytest.skip(f"axe-core is not installed at {AXE} (make node-deps runs npm ci)")
    context = browser.new_context(
        has_touch=True, is_mobile=True, viewport={"width": 390, "height": 844}
    )
    page = context.new_page()
    try:
        page.goto(f"{live_server.url}/e/people-panel?PROLIFIC_PID=a11y&STUDY_ID=s")
        wait_screen(page, "device")
        inject_axe(page)
        result = page.evaluate(
            "(tags) => axe.run(document, {runOnly: {type: 'tag', values: tags}})", TAGS
        )
        assert result["violations"] == []
    finally:
        context.close()


def luminance(rgb: tuple[int, int, int]) -> float:
    def channel(value: int) -> float:
        c = value / 255
        return c / 12.92 if c <= 0.04045 else ((c + 0.055) / 1.055) ** 2.4

    r, g, b = (channel(v) for v in rgb)
    return 0.2126 * r + 0.7152 * g + 0.0722 * b


def contrast(a: tuple[int, int, int], b: tuple[int, int, int]) -> float:
    """WCAG 2.1's contrast ratio (relative luminance, (L1 + 0.05) / (L2 + 0.05))."""
    high, low = sorted((luminance(a), luminance(b)), reverse=True)
    return (high + 0.05) / (low + 0.05)


def rgb(css: str) -> tuple[int, int, int]:
    return tuple(int(v) for v in re.findall(r"\d+", css)[:3])


def test_the_focus_ring_has_3_to_1_against_the_page_and_the_scale_is_a_labelled_group(
    page, live_server
):
    page.goto(f"{live_server.url}/e/people-test")
    wait_screen(page, "consent")
    page.keyboard.press("Tab")  # keyboard focus: the ring shows (focus-visible)
    page.keyboard.press("Shift+Tab")
    ring = page.evaluate(
        "() => { const s = getComputedStyle(document.activeElement); "
        "return [s.outlineColor, s.outlineStyle, s.outlineWidth, "
        "getComputedStyle(document.body).backgroundColor]; }"
    )
    outline, style, width, background = ring
    assert style == "solid" and float(width.rstrip("px")) >= 2
    # The ring sits 2 px outside the element, on the page, with a white gap (box-shadow) between
    # it and a dark button: both its neighbours are at least 3:1 from it.
    assert contrast(rgb(outline), rgb(background)) >= 3
    shadow = page.evaluate("getComputedStyle(document.activeElement).boxShadow")
    assert contrast(rgb(outline), rgb(shadow)) >= 3
    page.keyboard.press("Enter")
    wait_screen(page, "instructions")
    page.keyboard.press("Enter")
    play_and_wait(page, 0)
    group = page.get_by_role("radiogroup", name="How natural did the motion look?")
    assert group.get_by_role("radio").count() == 7
    assert group.get_by_role("radio", name="1, very unnatural").count() == 1
    assert group.get_by_role("radio", name="7, very natural").count() == 1


def test_a_screen_reader_hears_playing_rate_now_and_answer_stored(page, live_server):
    heard: list[str] = []
    page.expose_function("heard", heard.append)
    page.add_init_script(
        """
        new MutationObserver((changes) => {
          for (const change of changes) {
            const node = change.target;
            const region = node.nodeType === 1 ? node : node.parentElement;
            const live = region?.closest("[aria-live], [role=alert], [role=status]");
            if (live && live.textContent.trim()) window.heard(live.textContent.trim());
          }
        }).observe(document, {subtree: true, childList: true, characterData: true});
        """
    )
    page.goto(f"{live_server.url}/e/people-test")
    wait_screen(page, "consent")
    page.keyboard.press("Enter")
    wait_screen(page, "instructions")
    page.keyboard.press("Enter")
    play_and_wait(page, 0)
    page.keyboard.press("5")
    page.wait_for_function("() => document.getElementById('announce').textContent !== ''")
    assert "The clip is playing…" in heard
    assert any(text.startswith("Rate the clip now.") for text in heard)
    assert "Answer stored." in heard
    assert page.get_attribute("#announce", "aria-live") == "polite"
    assert page.get_attribute("#prompt", "aria-live") == "polite"
