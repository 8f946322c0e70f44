"""The dashboard in Chromium: its participant rows update by themselves as participants answer,
its buttons pause recruiting; and in development the admin login outlives a restart."""

from __future__ import annotations

import os
import uuid

import httpx
import pytest
from helpers.servers import LiveServer
from perceptlab.server.participation.installation import development_admin_token
from perceptlab.server.store.db import make_engine, make_sessionmaker

TOKEN = "t0ken-for-the-browser-dashboard"
PLAYED = "2026-12-14T10:00:00Z"


@pytest.fixture
def server(sqlite_url, experiments_dir):
    live = LiveServer(
        sqlite_url,
        experiments_dir,
        PERCEPTLAB_ADMIN_TOKEN=TOKEN,
        PERCEPTLAB_RATE_LIMIT_EXEMPT='["127.0.0.1"]',
    )
    live.start()
    yield live
    live.stop()


def answer(base: str, state: dict, index: int) -> None:
    body = {
        "trial_index": index,
        "value": 5,
        "rt_ms": 800,
        "plays": 1,
        "idempotency_key": uuid.uuid4().hex,
        "rating_enabled_at": PLAYED,
    }
    reply = httpx.post(f"{base}/api/participants/{state['token']}/responses", json=body)
    assert reply.status_code == 200, reply.text


def log_in(page, base: str, token: str) -> None:
    page.goto(f"{base}/admin/login")
    page.fill("input[name=token]", token)
    page.click("button[type=submit]")
    page.wait_for_url(f"{base}/admin")


def test_the_dashboard_row_updates_by_itself_when_a_participant_answers(page, server, tmp_path):
    base = server.url
    log_in(page, base, TOKEN)
    page.evaluate("window.notReloaded = true")
    section = page.locator("#experiment-demo")
    start = {"client_id": uuid.uuid4().hex}
    state = httpx.post(f"{base}/api/e/demo/participants", json=start).json()
    number = httpx.get(
        f"{base}/admin/e/demo/participants", headers={"Authorization": f"Bearer {TOKEN}"}
    ).json()["rows"][0]["participant"]
    row = section.locator(f'[data-rows="participants"] tr[data-participant="{number}"]')
    total = len(state["trials"])
    row.locator(".progress").filter(has_text=f"0/{total}").wait_for(timeout=10_000)
    answer(base, state, 0)
    answer(base, state, 1)
    row.locator(".progress").filter(has_text=f"2/{total}").wait_for(timeout=10_000)
    assert row.locator(".state").inner_text() == "in progress"
    for trial in state["trials"][2:]:
        answer(base, state, trial["index"])
    assert httpx.post(f"{base}/api/participants/{state['token']}/complete").is_success
    row.locator(".state").filter(has_text="completed").wait_for(timeout=10_000)
    code = row.locator(".completion-code").inner_text()
    assert (
        code
        and code == httpx.get(f"{base}/api/participants/{state['token']}").json()["completion_code"]
    )
    # A pilot session appears in the pilots' table, not the participants'.
    pilot = httpx.post(f"{base}/api/e/demo/participants", json={**start, "pilot": True}).json()
    answer(base, pilot, 0)
    section.locator('[data-rows="pilots"] tr.participant').first.wait_for(timeout=10_000)
    assert section.locator('[data-rows="participants"] tr.participant').count() == 1
    assert page.evaluate("window.notReloaded") is True  # all of it without a reload
    page.screenshot(path=str(tmp_path / "dashboard.png"), full_page=True)

    # Pause from the page: the badge says so, and a new participant is turned away.
    section.locator(".recruiting-actions button[value=pause]").click()
    section.locator('[data-name="recruiting"]').filter(has_text="paused").wait_for()
    refused = httpx.post(f"{base}/api/e/demo/participants", json={"client_id": "late-one"})
    assert refused.status_code == 403 and "paused" in refused.text
    section.locator(".recruiting-actions button[value=resume]").click()
    section.locator('[data-name="recruiting"]').filter(has_text="open").wait_for()
    # Exclude the participant from the page, with a reason.
    form = section.locator("form.decision")
    form.locator("input[name=participant]").fill(str(number))
    form.locator("input[name=reason]").fill("the clips did not play on their machine")
    form.locator("button[type=submit]").click()
    row.locator(".analysis").filter(has_text="excluded by the experimenter").wait_for()
    assert page.evaluate("window.notReloaded") is True


def test_the_development_admin_login_outlives_a_restart(sqlite_url, experiments_dir):
    """No PERCEPTLAB_ADMIN_TOKEN in development: the token comes from the installation's
    secret, so the same one (and the session cookie signed with it) works after a restart."""
    engine = make_engine(sqlite_url)
    with make_sessionmaker(engine)() as session:
        token = development_admin_token(session)
    engine.dispose()
    if "PERCEPTLAB_ADMIN_TOKEN" in os.environ:
        pytest.skip("PERCEPTLAB_ADMIN_TOKEN is set here: the server would use it")
    live = LiveServer(sqlite_url, experiments_dir)
    live.start()
    try:
        with httpx.Client(base_url=live.url) as client:
            login = client.post("/admin/login", data={"token": token})
            assert login.status_code == 303
            assert "Experiments" in client.get("/admin").text
            cookie = client.cookies.get("perceptlab_admin")
    finally:
        live.stop()
    live.start()
    try:
        again = httpx.get(f"{live.url}/admin", cookies={"perceptlab_admin": cookie})
        assert again.status_code == 200 and "Experiments" in again.text
    finally:
        live.stop()
