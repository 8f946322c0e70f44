"""The live dashboard's rows, the experimenter's decisions and recruiting (pause, resume,
close), through the admin routes as the dashboard's page and a program use them."""

from __future__ import annotations

import csv
import io
import os
import re
import subprocess
import sys
import uuid

import pytest
from helpers.paths import ROOT
from helpers.taking_part import app_client, begin, participant, started
from perceptlab.server.review.exclusions import screened_data

TOKEN = "t0ken-for-the-live-dashboard-tests"
BEARER = {"Authorization": f"Bearer {TOKEN}"}
PLAYED = "2026-12-14T10:00:00Z"


def answer(client, state: dict, index: int, value: int = 4):
    body = {
        "trial_index": index,
        "value": value,
        "rt_ms": 700,
        "plays": 1,
        "idempotency_key": uuid.uuid4().hex,
        "rating_enabled_at": PLAYED,
    }
    return client.post(f"/api/participants/{state['token']}/responses", json=body)


def finish_all(client, state: dict) -> None:
    for trial in state["trials"]:
        assert answer(client, state, trial["index"]).is_success
    assert client.post(f"/api/participants/{state['token']}/complete").is_success


def rows(client, slug="demo") -> dict[int, dict]:
    reply = client.get(f"/admin/e/{slug}/participants", headers=BEARER)
    assert reply.status_code == 200, reply.text
    return {row["participant"]: row for row in reply.json()["rows"]}


def logged_in(client) -> str:
    """Log in as a browser does; the dashboard page's CSRF token."""
    login = client.post("/admin/login", data={"token": TOKEN}, follow_redirects=False)
    assert login.status_code == 303
    page = client.get("/admin")
    return re.search(r'data-csrf="([0-9a-f]{64})"', page.text).group(1)


@pytest.mark.slow
def test_a_row_per_participant_with_progress_heartbeat_and_code(database_url, experiments_dir):
    with app_client(database_url, experiments_dir, admin_token=TOKEN) as client:
        quiet = started(client, "demo")
        busy = started(client, "demo")
        done = started(client, "demo")
        assert answer(client, busy, 0).is_success and answer(client, busy, 1).is_success
        finish_all(client, done)
        table = rows(client)
        ids = {
            name: participant(client, s).id
            for name, s in [("quiet", quiet), ("busy", busy), ("done", done)]
        }
        assert set(table) == set(ids.values())
        q, b, d = (table[ids[name]] for name in ("quiet", "busy", "done"))
        assert (q["answered"], b["answered"], d["answered"]) == (0, 2, d["trials"])
        assert q["trials"] == len(quiet["trials"])
        assert q["last_seen_at"] is None and b["last_seen_at"] is not None  # answers count
        assert (q["status"], d["status"]) == ("in_progress", "completed")
        assert d["completion_code"] and d["completed_at"] and q["completion_code"] is None
        assert q["excluded"] and q["exclusion_reason"] == "session not completed"  # demo's rule
        # A heartbeat is seen; the stamp changes with it, and an unchanged poll is the stamp only.
        stamp = client.get("/admin/e/demo/participants", headers=BEARER).json()["stamp"]
        unchanged = client.get(f"/admin/e/demo/participants?since={stamp}", headers=BEARER)
        assert unchanged.json() == {"stamp": stamp, "unchanged": True}
        assert client.post(f"/api/participants/{quiet['token']}/heartbeat").status_code == 204
        after = client.get(f"/admin/e/demo/participants?since={stamp}", headers=BEARER).json()
        assert after["stamp"] != stamp and "rows" in after
        seen = {row["participant"]: row for row in after["rows"]}[ids["quiet"]]
        assert seen["last_seen_at"] is not None
        # Nobody else's rows, and nothing without the token.
        assert client.get("/admin/e/demo/participants").status_code == 401


@pytest.mark.slow
def test_a_decision_is_stored_with_its_reason_and_followed(database_url, experiments_dir):
    with app_client(database_url, experiments_dir, admin_token=TOKEN) as client:
        kept, doubtful, unfinished = (started(client, "demo") for _ in range(3))
        finish_all(client, kept)
        finish_all(client, doubtful)
        for trial in unfinished["trials"][:4]:  # practice, then main trials
            assert answer(client, unfinished, trial["index"]).is_success
        assert not all(trial["practice"] for trial in unfinished["trials"][:4])
        number = {
            name: participant(client, s).id
            for name, s in [("kept", kept), ("doubtful", doubtful), ("unfinished", unfinished)]
        }
        csrf = logged_in(client)
        url = "/admin/e/demo/decisions"
        exclude = {
            "participant": number["doubtful"],
            "decision": "exclude",
            "reason": "said they had the sound off",
        }
        # From the browser without the page's CSRF token: refused, and nothing stored.
        refused = client.post(url, data=exclude)
        assert refused.status_code == 401 and refused.json()["detail"][0]["loc"] == ["csrf"]
        assert rows(client)[number["doubtful"]]["decision"] is None
        wrong = client.post(url, data={**exclude, "csrf": "0" * 64})
        assert wrong.status_code == 401
        # No reason: refused, saying so.
        blank = client.post(url, data={**exclude, "reason": "  ", "csrf": csrf})
        assert blank.status_code == 422 and blank.json()["detail"][0]["loc"] == ["reason"]
        stored = client.post(url, data={**exclude, "csrf": csrf}, follow_redirects=False)
        assert stored.status_code == 303 and stored.headers["location"] == "/admin#experiment-demo"
        # A program with the Bearer token: JSON back. Include one the rules would leave out.
        include = {
            "participant": number["unfinished"],
            "decision": "include",
            "reason": "pilot of the analysis",
        }
        assert client.post(url, json=include, headers=BEARER).json()["decision"] == "include"
        table = rows(client)
        assert table[number["doubtful"]]["excluded"]
        assert table[number["doubtful"]]["exclusion_reason"] == (
            "excluded by the experimenter: said they had the sound off"
        )
        assert not table[number["unfinished"]]["excluded"]
        assert table[number["unfinished"]]["decision_reason"] == "pilot of the analysis"
        with client.app.state.db.sessions() as session:
            screened = screened_data(session, "demo")
        assert set(screened.data["participant"]) == {number["kept"], number["unfinished"]}
        # The export carries the decisions.
        exported = client.get("/admin/e/demo/export.csv", headers=BEARER).text
        decided = {
            int(r["participant"]): (r["decision"], r["decision_reason"])
            for r in csv.DictReader(io.StringIO(exported))
        }
        assert decided[number["doubtful"]] == ("exclude", "said they had the sound off")
        assert decided[number["kept"]] == ("", "")
        # Cleared: the rules decide again.
        clear = {"participant": number["unfinished"], "decision": "clear", "csrf": csrf}
        assert client.post(url, data=clear, follow_redirects=False).status_code == 303
        assert rows(client)[number["unfinished"]]["exclusion_reason"] == "session not completed"
        broken = client.post(
            url, content=b"{not json", headers={**BEARER, "content-type": "application/json"}
        )
        assert broken.status_code == 422 and broken.json()["detail"][0]["loc"] == ["body"]
        unknown = client.post(url, json={**include, "participant": 99999}, headers=BEARER)
        assert unknown.status_code == 422 and unknown.json()["detail"][0]["loc"] == ["participant"]


@pytest.mark.slow
def test_paused_and_closed_studies_refuse_new_participants_and_let_started_ones_finish(
    database_url, experiments_dir
):
    with app_client(database_url, experiments_dir, admin_token=TOKEN) as client:
        early = started(client, "demo")
        csrf = logged_in(client)
        url = "/admin/e/demo/recruiting"
        assert '"entry": null' in client.get("/e/demo").text  # read, and kept for other pages
        assert client.post(url, data={"action": "pause"}).status_code == 401  # no CSRF token
        paused = client.post(url, data={"action": "pause", "csrf": csrf}, follow_redirects=False)
        assert paused.status_code == 303
        assert '"problem": "paused"' in client.get("/e/demo").text, "the dashboard's, at once"
        refused = begin(client, "demo")
        assert refused.status_code == 403
        assert "paused" in refused.json()["detail"][0]["msg"]
        assert started(client, "demo", pilot=True)["token"]  # a pilot may try it while paused
        finish_all(client, early)  # a started session finishes
        assert rows(client)[participant(client, early).id]["status"] == "completed"
        assert rows_recruiting(client) == "paused"
        closed = client.post(url, json={"action": "close"}, headers=BEARER)
        assert closed.json() == {"recruiting": "closed"}
        for pilot in (False, True):
            shut = begin(client, "demo", pilot=pilot)
            assert shut.status_code == 403 and "closed" in shut.json()["detail"][0]["msg"]
        bad = client.post(url, json={"action": "explode"}, headers=BEARER)
        assert bad.status_code == 422 and bad.json()["detail"][0]["loc"] == ["action"]
        assert client.post(url, json={"action": "resume"}, headers=BEARER).json() == {
            "recruiting": "open"
        }
        assert begin(client, "demo").status_code == 200
        assert 'class="recruiting recruiting-open"' in client.get("/admin").text


def rows_recruiting(client) -> str:
    return client.get("/admin/e/demo/participants", headers=BEARER).json()["recruiting"]


@pytest.mark.slow
def test_recruiting_from_the_command_line(database_url, experiments_dir):
    with app_client(database_url, experiments_dir) as client:
        started(client, "demo")  # the experiment is recorded once served

        def perceptlab(*args):
            env = {**os.environ, "DATABASE_URL": database_url}
            return subprocess.run(
                [sys.executable, "-m", "perceptlab", "recruiting", *args],
                cwd=ROOT,
                env=env,
                capture_output=True,
                text=True,
                check=False,
                timeout=120,
            )

        paused = perceptlab("pause", "demo")
        assert paused.returncode == 0, paused.stderr
        assert paused.stdout == "demo: recruiting paused\n"
        assert "sessions already started may finish" in paused.stderr
        assert begin(client, "demo").status_code == 403  # the app sees it at once
        assert perceptlab("status", "demo").stdout == "demo: recruiting paused\n"
        assert perceptlab("resume", "demo").stdout == "demo: recruiting open\n"
        assert begin(client, "demo").status_code == 200
        missing = perceptlab("close", "nope")
        assert missing.returncode == 1 and "no experiment 'nope'" in missing.stderr
