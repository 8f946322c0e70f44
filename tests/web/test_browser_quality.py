"""A session the design's quality rules hold back, in Chromium: taken by keyboard with one
rating throughout on a Prolific design (tests/designs/quality-panel.yaml), it ends on the
page that says the session is kept for review, with no code and no redirect to Prolific."""

from __future__ import annotations

import json
import uuid

from helpers.browser import rate_likert, wait_screen


def test_a_held_session_ends_without_a_code_or_a_redirect(page, live_server):
    pid = uuid.uuid4().hex[:24]
    start = f"{live_server.url}/e/quality-panel?PROLIFIC_PID={pid}&STUDY_ID=s&SESSION_ID=x"
    page.goto(start)
    wait_screen(page, "instructions")
    page.keyboard.press("Enter")
    for index in range(5):  # four clips and the catch trial, each answered 4
        wait_screen(page, "trial")
        rate_likert(page, index, 4)
    wait_screen(page, "done")
    assert page.is_visible("#held") and "kept for review" in page.inner_text("#held")
    assert not page.is_visible("#code-line") and not page.is_visible("#code-panel")
    assert page.inner_text("#completion-code") == ""
    assert page.url == start  # not sent to Prolific
    assert "QU4L1TY" not in page.content()
    codes = live_server.cli("codes", "quality-panel", "--format", "json")
    assert codes.returncode == 0, codes.stderr
    [row] = json.loads(codes.stdout)["rows"]
    assert row["completion_code"] == "" and "code held back" in row["flags"]
