"""Choice trials (2AFC) in Debian's Chromium: a fixed-pair design by keyboard alone (Space plays
both clips, 1 or F chooses the first, 2 or J the second), checked against the export's
first / second / chosen and the order the page showed; by touch on a phone (side by side); and
axe-core finds no WCAG 2.1 A/AA violation on the choice screen."""

from __future__ import annotations

import csv
import hashlib
import io
from collections.abc import Callable

import httpx
from helpers.browser import (
    PHONE,
    check_screen,
    context_page,
    epoch_ms,
    session_state,
    wait_screen,
)
from perceptlab.server.schemas import ResponseCreate

# Keeps every text the prompt (a polite live region) says, in order.
PROMPTS = """
window.__prompts = [];
const prompt = document.getElementById("prompt");
new MutationObserver(() => {
  const text = prompt.textContent;
  if (text && window.__prompts.at(-1) !== text) window.__prompts.push(text);
}).observe(prompt, {childList: true, characterData: true, subtree: true});
"""


def stimulus_of_url(server, experiments, slug: str) -> Callable[[str], str]:
    """Clip URL -> stimulus id: a clip is published under the hash of its bytes, so it is told
    by comparing those bytes with the design's files."""
    folder = experiments / "clips" / slug
    by_hash = {hashlib.sha256(p.read_bytes()).hexdigest(): p.stem for p in folder.glob("*.mp4")}

    def stimulus(url: str) -> str:
        return by_hash[hashlib.sha256(httpx.get(server.url + url).content).hexdigest()]

    return stimulus


def export_rows(server, slug: str) -> list[dict]:
    exported = server.cli("export", slug, "--format", "csv")
    assert exported.returncode == 0, exported.stderr
    return list(csv.DictReader(io.StringIO(exported.stdout)))


def test_a_fixed_pair_session_by_keyboard_exports_what_was_chosen_in_the_order_shown(
    page, live_server, experiments_dir
):
    page.goto(f"{live_server.url}/e/choice-page")
    wait_screen(page, "consent")
    declared = page.evaluate("import('/static/trials/choice.js').then((trial) => trial.info)")
    assert declared["name"] == "choose-clip"
    # The rating trial's fields, except the several scales a choice has none of (the key and
    # the carried events added by the session and its outbox).
    carried = {"idempotency_key", "events", "scales"}
    assert {*declared["data"], *carried} == set(ResponseCreate.model_fields)
    page.keyboard.press("Enter")
    wait_screen(page, "instructions")
    keys = page.inner_html("#keys-text")
    for key in ("Space", "1", "F", "2", "J"):
        assert f"<kbd>{key}</kbd>" in keys, keys
    assert "play both clips" in keys
    page.keyboard.press("Enter")
    page.evaluate(PROMPTS)
    presses = ["1", "j", "F", "2"]  # lower and upper case: the key, not the character, counts
    for index, key in enumerate(presses):
        page.wait_for_selector(f"body[data-trial='{index}'][data-phase='ready']")
        assert page.inner_text("#progress") == f"Trial {index + 1} of 4"
        assert page.inner_text("#choice-question") == "Which blink looked more natural?"
        page.keyboard.press("2")  # before the clips have played, an answer does nothing
        assert page.get_attribute("body", "data-phase") == "ready"
        assert page.is_disabled("#choose-1") and page.is_disabled("#choose-2")
        page.keyboard.press("Space")
        page.wait_for_selector(f"body[data-trial='{index}'][data-phase='answering']")
        assert page.is_enabled("#choose-1") and page.is_enabled("#choose-2")
        page.keyboard.press(key)
    wait_screen(page, "done")
    prompts = page.evaluate("window.__prompts")
    # Each trial said, in turn: press Space, clip 1 plays, clip 2 plays, choose.
    said = [p for p in prompts if p.startswith(("Press Space", "Clip ", "Choose now"))]
    one_trial = [
        "Press Space (or click the picture) to play both clips",
        "Clip 1 is playing…",
        "Clip 2 is playing…",
        "Choose now: 1 or F for the first clip, 2 or J for the second.",
    ]
    assert said == one_trial * 4, prompts

    state = session_state(page, live_server, "choice-page")
    stimulus = stimulus_of_url(live_server, experiments_dir, "choice-page")
    shown = [[stimulus(url) for url in trial["clip_urls"]] for trial in state["trials"]]
    assert [trial["clip_url"] for trial in state["trials"]] == [
        trial["clip_urls"][0] for trial in state["trials"]
    ]
    rows = export_rows(live_server, "choice-page")
    assert [int(row["trial"]) for row in rows] == [0, 1, 2, 3]
    positions = [1 if key in "1fF" else 2 for key in presses]
    assert [int(float(row["response"])) for row in rows] == positions
    for row, (first, second), position in zip(rows, shown, positions, strict=True):
        assert row["trial_type"] == "choice"
        assert (row["first"], row["second"]) == (first, second)
        chosen, unchosen = (first, second) if position == 1 else (second, first)
        assert (row["chosen"], row["unchosen"]) == (chosen, unchosen)
        assert row["chosen_level"] == chosen.split("-")[1]
        assert row["plays"] == "1"
        assert row["shown_at"] <= row["rating_enabled_at"] <= row["responded_at"]
        assert 0 <= float(row["rt_ms"]) < 10_000
        # Measured in the page: key press to the first frame (the clips were preloaded). How long
        # that takes depends on the machine and its load, so the bound is the trial's own clock,
        # not a fixed second: the press and the first frame fall between both clips being
        # ready to play (shown_at) and the second's end opening the rating (rating_enabled_at).
        ready_to_rating = epoch_ms(row["rating_enabled_at"]) - epoch_ms(row["shown_at"])
        assert 0 <= float(row["play_delay_ms"]) < ready_to_rating
        assert int(row["dropped_frames"]) >= 0
    # Counterbalanced: both pairs, each in both orders; "ab" and "ba" tell the two orders apart.
    pairs = [(f"c-model-{k}", f"c-linear-{k}") for k in (1, 2)]
    assert sorted(map(tuple, shown)) == sorted(pairs + [(b, a) for a, b in pairs])
    orders = {row["first"].split("-")[1]: set() for row in rows}
    for row in rows:
        orders[row["first"].split("-")[1]].add(row["order"])
    assert sorted(orders["model"] | orders["linear"]) == ["ab", "ba"]
    assert len(orders["model"]) == len(orders["linear"]) == 1


def test_a_phone_session_by_touch_side_by_side(browser, live_server, experiments_dir):
    context, page, errors = context_page(browser, **PHONE)
    try:
        page.goto(f"{live_server.url}/e/choice-side")
        wait_screen(page, "consent")
        page.tap("#consent-agree")
        wait_screen(page, "instructions")
        keys = page.inner_text("#keys-text")
        assert "tap the picture to play both clips" in keys and "Press" not in keys
        page.tap("#instructions-start")
        for index, button in enumerate(["#choose-2", "#choose-1"]):
            page.wait_for_selector(f"body[data-trial='{index}'][data-phase='ready']")
            assert page.inner_text("#prompt") == "Tap the picture to play both clips"
            # Both clips and their labels are on the screen, side by side, within its width.
            boxes = [page.query_selector(f"#{id}").bounding_box() for id in ("clip", "clip-2")]
            assert boxes[0]["x"] + boxes[0]["width"] <= boxes[1]["x"]
            assert boxes[0]["x"] >= 0 and boxes[1]["x"] + boxes[1]["width"] <= 390
            assert abs(boxes[0]["y"] - boxes[1]["y"]) < 1
            assert page.is_visible("#clip-label-1") and page.is_visible("#clip-label-2")
            page.tap("#stage")
            page.wait_for_selector(f"body[data-trial='{index}'][data-phase='answering']")
            assert page.inner_text("#prompt").startswith("Choose now: tap 1")
            answers = [page.query_selector(id).bounding_box() for id in ("#choose-1", "#choose-2")]
            assert all(b["height"] >= 44 and b["y"] + b["height"] <= 844 for b in answers)
            if index == 0:
                check_screen(page, "choice side by side, phone, answering")
            page.tap(button)
        wait_screen(page, "done")
    finally:
        context.close()
    assert not errors, errors
    rows = export_rows(live_server, "choice-side")
    assert [int(float(row["response"])) for row in rows] == [2, 1]
    assert sorted(row["order"] for row in rows) == ["ab", "ba"]
    for row in rows:
        expected = row["second"] if row["response"].startswith("2") else row["first"]
        assert row["chosen"] == expected


def test_the_choice_screen_has_no_violations(page, live_server):
    page.goto(f"{live_server.url}/e/choice-page")
    wait_screen(page, "consent")
    page.keyboard.press("Enter")
    wait_screen(page, "instructions")
    check_screen(page, "instructions, choice design")
    page.keyboard.press("Enter")
    page.wait_for_selector("body[data-trial='0'][data-phase='ready']")
    check_screen(page, "choice, ready")
    page.keyboard.press("Space")
    page.wait_for_selector("body[data-trial='0'][data-phase='playing']")
    check_screen(page, "choice, playing")
    page.wait_for_selector("body[data-trial='0'][data-phase='answering']")
    check_screen(page, "choice, answering")
    # The two answers are one labelled group, reached by Tab, with a visible focus ring.
    group = page.query_selector(".choice-buttons")
    assert group.get_attribute("role") == "group"
    label = page.inner_text(f"#{group.get_attribute('aria-labelledby')}")
    assert label == "Which blink looked more natural?"
    page.focus("#choose-1")
    page.keyboard.press("Tab")
    assert page.evaluate("document.activeElement.id") == "choose-2"
    ring = page.evaluate("getComputedStyle(document.activeElement).outlineStyle")
    assert ring == "solid"
    check_screen(page, "choice, focus on an answer")
    page.keyboard.press("Enter")  # a focused answer button answers with Enter, as any button
    page.wait_for_selector("body[data-trial='1'][data-phase='ready']")
