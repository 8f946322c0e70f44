"""Languages, in Debian's Chromium: a whole session in German (the catalog's texts and the
design's own, `lang="de"`, exported like any other), and a right-to-left study laid out from
the right (`dir="rtl"`: the scale's 1 on the right, the slider's arrows following it)."""

from __future__ import annotations

import csv
import io
import json
from importlib.resources import files

import yaml
from helpers.browser import play_and_wait, shots, wait_screen
from helpers.servers import LiveServer

ENGLISH = json.loads((files("perceptlab.web") / "messages" / "en.json").read_text("utf-8"))


def no_english(text: str) -> None:
    """None of the catalog's English sentences (longer than a key name) is on the screen."""
    found = [value for value in ENGLISH.values() if len(value) > 12 and value in text]
    assert found == [], found


def test_a_whole_session_in_german(page, live_server):
    page.goto(f"{live_server.url}/e/people-de")
    wait_screen(page, "consent")
    assert page.get_attribute("html", "lang") == "de"
    assert page.get_attribute("html", "dir") == "ltr"
    assert page.inner_text("#consent-agree") == "Ich stimme zu und möchte teilnehmen (Eingabetaste)"
    assert page.inner_text("#consent-decline") == "Ich stimme nicht zu"
    no_english(page.inner_text("main"))
    page.keyboard.press("Enter")
    wait_screen(page, "instructions")
    keys = page.inner_text("#keys-text")
    assert keys == (
        "Drücken Sie in jedem Durchgang die Leertaste, um den Clip abzuspielen, und bewerten "
        "Sie ihn dann mit den Tasten 1–7."
    )
    assert page.inner_text("#withdraw-open") == "Abbrechen und Teilnahme zurückziehen"
    page.keyboard.press("Enter")
    pressed = [3, 7, 1]
    for index, value in enumerate(pressed):
        page.wait_for_selector(f"body[data-trial='{index}'][data-phase='ready']")
        assert page.inner_text("#progress") == f"Durchgang {index + 1} von 3"
        assert page.inner_text("#prompt") == (
            "Drücken Sie die Leertaste (oder klicken Sie auf den Clip), um ihn abzuspielen"
        )
        play_and_wait(page, index)
        assert page.inner_text("#prompt").startswith("Bewerten Sie jetzt den Clip. Drücken")
        assert page.inner_text("#question") == "Wie natürlich sah die Bewegung aus?"
        no_english(page.inner_text("main"))
        page.keyboard.press(str(value))
    wait_screen(page, "done")
    end = page.inner_text("#screen-end")
    assert "Ihr Abschlusscode:" in end and end.count("Vielen Dank für Ihre Teilnahme") == 1
    assert end.count("gespeichert") == 1 and "Sie können dieses Fenster jetzt schließen." in end
    no_english(end)
    rows = list(csv.DictReader(io.StringIO(live_server.cli("export", "people-de").stdout)))
    assert [int(float(row["response"])) for row in rows] == pressed
    # A page about this study, in its language too.
    reply = page.goto(f"{live_server.url}/e/people-de?PROLIFIC_PID=x")
    assert reply.status == 200 and page.get_attribute("html", "lang") == "de"
    # A page about no study: the browser's language, when it is shipped.
    context = page.context.browser.new_context(locale="de-DE")
    other = context.new_page()
    other.goto(f"{live_server.url}/e/gibt-es-nicht")
    assert other.inner_text("h1") == "Diese Studie wurde nicht gefunden"
    assert other.get_attribute("html", "lang") == "de"
    context.close()


def test_a_right_to_left_study_is_laid_out_from_the_right(
    page, sqlite_url, experiments_dir, tmp_path
):
    folder = tmp_path / "rtl"
    folder.mkdir()
    design = yaml.safe_load((experiments_dir / "people-test.yaml").read_text())
    # A study in Hebrew gives every text itself (no Hebrew catalog ships); these stand in for a
    # translation, marked so the test can tell them from the English.
    design.update(
        slug="people-rtl",
        language="he",
        texts={key: f"עברית {value}" for key, value in ENGLISH.items()},
        consent="הסכמה לניסוי",
        clips={"dir": str(experiments_dir / "clips" / "people-test")},
    )
    design["scale"]["anchors"] = {1: "לא טבעי", 7: "טבעי"}
    (folder / "people-rtl.yaml").write_text(yaml.safe_dump(design, allow_unicode=True))
    server = LiveServer(sqlite_url, folder)
    server.start()
    try:
        page.goto(f"{server.url}/e/people-rtl")
        wait_screen(page, "consent")
        assert page.get_attribute("html", "dir") == "rtl"
        assert page.get_attribute("html", "lang") == "he"
        assert page.inner_text("#consent-decline").startswith("עברית")
        agree = page.query_selector("#consent-agree").bounding_box()
        decline = page.query_selector("#consent-decline").bounding_box()
        assert agree["x"] > decline["x"]  # the first choice on the right
        page.keyboard.press("Enter")
        wait_screen(page, "instructions")
        page.keyboard.press("Enter")
        play_and_wait(page, 0)
        one = page.query_selector(".likert-point[data-value='1']").bounding_box()
        seven = page.query_selector(".likert-point[data-value='7']").bounding_box()
        assert one["x"] > seven["x"]  # read from the right: 1 is first
        page.screenshot(path=str(shots(tmp_path) / "rtl-scale.png"), full_page=True)
        page.keyboard.press("2")
        page.wait_for_selector("body[data-trial='1'][data-phase='ready']")
    finally:
        server.stop()
