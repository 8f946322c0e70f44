"""One play per trial on a design without replays (`replays: false`), in Debian's Chromium, checked
in the export: "Stop and withdraw" opened after the clip played and left by "No, go on" or by
Escape, a reload after the clip played, and a tab switch, leave the trial's rating open,
without a second play (a choice trial's answer too); the answer says one play, and its time is
counted from that play."""

from __future__ import annotations

import csv
import io

from helpers.browser import epoch_ms, play_and_wait, rate_likert, session_state, wait_screen


def begin(page, url: str) -> None:
    page.goto(f"{url}/e/people-test")  # three trials, 7-point Likert, no replays
    wait_screen(page, "consent")
    page.keyboard.press("Enter")
    wait_screen(page, "instructions")
    page.keyboard.press("Enter")


def plays_of(page) -> int:
    """How often the page's clip element has started playing since the page loaded."""
    return page.evaluate("window.__plays")


def count_plays(page) -> None:
    page.add_init_script(
        """window.__plays = 0;
        document.addEventListener("play", () => (window.__plays += 1), true);"""
    )


def exported(server) -> list[dict[str, str]]:
    done = server.cli("export", "people-test", "--format", "csv")
    assert done.returncode == 0, done.stderr
    return list(csv.DictReader(io.StringIO(done.stdout)))


def no_second_play(page, index: int) -> None:
    """The trial is back at its rating, and the start key plays nothing."""
    page.wait_for_selector(f"body[data-trial='{index}'][data-phase='rating']")
    before = plays_of(page)
    page.keyboard.press("Space")
    page.wait_for_timeout(300)  # a play would have begun by now (the clip is in memory)
    assert plays_of(page) == before
    assert page.get_attribute("body", "data-phase") == "rating"
    assert page.get_attribute("body", "data-screen") == "trial"


def test_the_withdraw_dialog_after_the_play_does_not_play_the_clip_again(page, live_server):
    count_plays(page)
    begin(page, live_server.url)
    play_and_wait(page, 0)
    assert plays_of(page) == 1
    page.click("#withdraw-open")
    wait_screen(page, "withdraw")
    page.click("#withdraw-cancel")  # "No, go on"
    no_second_play(page, 0)
    page.keyboard.press("5")
    play_and_wait(page, 1)
    page.keyboard.press("Tab")  # somewhere on the page; Escape closes the dialog from anywhere
    page.click("#withdraw-open")
    wait_screen(page, "withdraw")
    assert page.get_attribute("#screen-withdraw", "role") == "alertdialog"
    page.keyboard.press("Escape")
    no_second_play(page, 1)
    # The focus is back on the page, where the trial's keys work (not on a button Space presses).
    assert page.evaluate("document.activeElement === document.body")
    page.keyboard.press("2")
    rate_likert(page, 2, 7)
    wait_screen(page, "done")
    rows = exported(live_server)
    assert [row["response"] for row in rows] == ["5", "2", "7"]
    assert [row["plays"] for row in rows] == ["1", "1", "1"]
    assert plays_of(page) == 3, "one play per trial"


def test_a_reload_after_the_play_opens_the_rating_without_a_second_play(page, live_server):
    count_plays(page)
    begin(page, live_server.url)
    play_and_wait(page, 0)
    opened = page.evaluate("Date.now()")
    page.wait_for_selector("body[data-outbox='0']")  # the play is told to the server
    assert session_state(page, live_server, "people-test")["due_plays"] == 1
    page.wait_for_timeout(1500)
    page.reload()
    no_second_play(page, 0)
    assert plays_of(page) == 0, "this page never played the clip"
    page.keyboard.press("6")
    page.wait_for_selector("body[data-trial='1'][data-phase='ready']")
    answered = page.evaluate("Date.now()")
    page.wait_for_selector("body[data-outbox='0']")
    (row, *_) = exported(live_server)
    assert (row["response"], row["plays"]) == ("6", "1")
    # Timed from the one play (before the reload), not from the reloaded page's start.
    assert float(row["rt_ms"]) >= 1500
    assert abs(epoch_ms(row["rating_enabled_at"]) - opened) < 1000
    assert float(row["rt_ms"]) <= answered - opened + 1000


def test_a_reload_without_this_browsers_record_takes_the_servers_count(page, live_server):
    count_plays(page)
    begin(page, live_server.url)
    play_and_wait(page, 0)
    page.wait_for_selector("body[data-outbox='0']")
    # The browser's own record of the play is gone; the server's state still says it.
    page.evaluate(
        """Object.keys(localStorage).filter((key) => key.includes(".played."))
            .forEach((key) => localStorage.removeItem(key))"""
    )
    page.reload()
    no_second_play(page, 0)
    page.keyboard.press("4")
    rate_likert(page, 1, 3)
    rate_likert(page, 2, 3)
    wait_screen(page, "done")
    assert [row["plays"] for row in exported(live_server)] == ["1", "1", "1"]


def switch_tab(page) -> None:
    """The page hidden and shown again, as a tab switch does (headless Chromium keeps every tab
    visible, so the document says hidden and the page gets the events a switch sends)."""
    page.evaluate(
        """() => {
            const hidden = (value) => {
                Object.defineProperty(document, "hidden", { value, configurable: true });
                const visibility = { value: value ? "hidden" : "visible", configurable: true };
                Object.defineProperty(document, "visibilityState", visibility);
                document.dispatchEvent(new Event("visibilitychange"));
            };
            hidden(true);
            window.dispatchEvent(new Event("blur"));
            hidden(false);
            window.dispatchEvent(new Event("focus"));
        }"""
    )


def test_switching_tabs_after_the_play_keeps_the_trial_as_it_is(page, live_server):
    count_plays(page)
    begin(page, live_server.url)
    play_and_wait(page, 0)
    switch_tab(page)
    page.wait_for_selector("body[data-outbox='0']")  # the page has read the session again
    no_second_play(page, 0)
    page.keyboard.press("3")
    play_and_wait(page, 1)
    page.keyboard.press("4")
    rate_likert(page, 2, 5)
    wait_screen(page, "done")
    assert [row["plays"] for row in exported(live_server)] == ["1", "1", "1"]
    assert plays_of(page) == 3


def test_a_choice_trial_goes_on_and_reloads_at_its_answer_without_playing_the_pair_again(
    page, live_server
):
    count_plays(page)  # counts each clip of a pair: two per play
    page.goto(f"{live_server.url}/e/choice-page")  # four fixed pairs, no replays
    wait_screen(page, "consent")
    page.keyboard.press("Enter")
    wait_screen(page, "instructions")
    page.keyboard.press("Enter")
    page.wait_for_selector("body[data-trial='0'][data-phase='ready']")
    page.keyboard.press("Space")
    page.wait_for_selector("body[data-trial='0'][data-phase='answering']")
    page.click("#withdraw-open")
    wait_screen(page, "withdraw")
    page.keyboard.press("Escape")
    page.wait_for_selector("body[data-trial='0'][data-phase='answering']")
    page.keyboard.press("Space")
    page.wait_for_timeout(300)
    assert plays_of(page) == 2 and page.is_enabled("#choose-1")
    page.wait_for_selector("body[data-outbox='0']")
    page.reload()
    page.wait_for_selector("body[data-trial='0'][data-phase='answering']")
    page.keyboard.press("Space")
    page.wait_for_timeout(300)
    assert plays_of(page) == 0
    page.keyboard.press("1")
    page.wait_for_selector("body[data-trial='1'][data-phase='ready']")
    page.wait_for_selector("body[data-outbox='0']")
    done = live_server.cli("export", "choice-page", "--format", "csv")
    assert done.returncode == 0, done.stderr
    (row,) = csv.DictReader(io.StringIO(done.stdout))
    assert row["plays"] == "1"
