"""The dashboard: behind its token, showing progress per between cell, exports and the report."""

from __future__ import annotations

import uuid

import pytest
from perceptlab.server.config import Settings
from perceptlab.server.http.app import create_app

TOKEN = "t0ken-for-the-dashboard-tests"


@pytest.fixture
def admin_client(database_url, experiments_dir):
    from fastapi.testclient import TestClient

    settings = Settings(
        database_url=database_url, experiments_dir=experiments_dir, admin_token=TOKEN
    )
    with TestClient(create_app(settings)) as client:
        yield client


def take_part(client, slug, answers=True):
    state = client.post(f"/api/e/{slug}/participants", json={"client_id": uuid.uuid4().hex}).json()
    if answers:
        for trial in state["trials"]:
            body = {
                "trial_index": trial["index"],
                "value": 4,
                "rt_ms": 500,
                "plays": 1,
                "idempotency_key": uuid.uuid4().hex,
                "rating_enabled_at": "2026-12-14T10:00:00Z",
            }
            assert client.post(
                f"/api/participants/{state['token']}/responses", json=body
            ).is_success
        assert client.post(f"/api/participants/{state['token']}/complete").is_success
    return state


def test_nothing_is_shown_without_the_token(admin_client):
    for path in [
        "/admin",
        "/admin/api/experiments",
        "/admin/e/demo/export.csv",
        "/admin/e/demo/report",
    ]:
        reply = admin_client.get(path)
        assert reply.status_code == 401, path
        assert reply.json()["detail"][0]["loc"] == ["token"]
    wrong = admin_client.get("/admin", headers={"Authorization": "Bearer " + "x" * len(TOKEN)})
    assert wrong.status_code == 401
    refused = admin_client.post("/admin/login", data={"token": "nope"}, follow_redirects=False)
    assert refused.status_code == 401 and "not the admin token" in refused.text
    assert "perceptlab_admin" not in refused.cookies


@pytest.mark.slow
def test_progress_per_between_cell_exports_and_report_behind_the_token(admin_client):
    for _ in range(3):
        take_part(admin_client, "assign-test")
    take_part(admin_client, "assign-test", answers=False)
    for _ in range(3):
        take_part(admin_client, "demo")
    login = admin_client.post("/admin/login", data={"token": TOKEN}, follow_redirects=False)
    assert login.status_code == 303 and login.headers["location"] == "/admin"
    cookie = login.headers["set-cookie"]
    assert TOKEN not in cookie  # a signed expiry, not the master token
    assert "HttpOnly" in cookie and "SameSite=strict" in cookie and "Max-Age=43200" in cookie
    page = admin_client.get("/admin")  # the cookie set by the login
    assert page.status_code == 200 and "Assignment test" in page.text
    summary = admin_client.get("/admin/e/assign-test").json()
    assert (summary["started"], summary["completed"]) == (4, 3)
    cells = {cell["between"]["character"]: cell for cell in summary["cells"]}
    assert sorted(c["completed"] + c["in_progress"] for c in cells.values()) == [1, 1, 2]
    assert all(cell["quota"] == 20 for cell in cells.values())
    # The demo's exclusion rules leave out sessions that did not reach the end.
    take_part(admin_client, "demo", answers=False)
    demo = admin_client.get("/admin/e/demo").json()
    assert [entry["reason"] for entry in demo["excluded"]] == ["session not completed"]
    assert '<span data-count="excluded">1</span> excluded from the analysis' in (
        admin_client.get("/admin").text
    )
    csv_text = admin_client.get("/admin/e/demo/export.csv").text
    assert csv_text.splitlines()[0].startswith("experiment,version,participant")
    assert len(csv_text.splitlines()) == 1 + 3 * 20
    report = admin_client.get("/admin/e/demo/report")
    assert report.status_code == 200 and "profile" in report.text and "<svg" in report.text
    # styled under the app's CSP (style-src 'self'): a linked sheet, nothing inline
    assert '<link rel="stylesheet" href="/admin/report.css">' in report.text
    assert "<style" not in report.text
    sheet = admin_client.get("/admin/report.css")
    assert sheet.status_code == 200 and sheet.headers["content-type"].startswith("text/css")
    assert "table{" in sheet.text


def test_production_refuses_to_start_without_a_real_token(database_url, experiments_dir):
    for token in (None, "changeme"):
        settings = Settings(
            database_url=database_url,
            experiments_dir=experiments_dir,
            environment="production",
            admin_token=token,
        )
        with pytest.raises(RuntimeError, match="PERCEPTLAB_ADMIN_TOKEN must be set"):
            create_app(settings)
