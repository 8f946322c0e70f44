"""One participant's page on the dashboard: behind the admin token, their ratings by condition
on the scale's range, every answered trial with its rt, and the flags on them; linked from
their row of the dashboard's table. And the dashboard's report, its figures on the scale's
range."""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET

import pytest
from helpers.taking_part import answer, app_client, participant, start

TOKEN = "t0ken-for-the-participant-page"
BEARER = {"Authorization": f"Bearer {TOKEN}"}
SVG = "{http://www.w3.org/2000/svg}"


@pytest.fixture
def admin_client(database_url, experiments_dir):
    with app_client(database_url, experiments_dir, admin_token=TOKEN) as client:
        yield client


def rated(client, values) -> dict:
    """A demo session answering its trials in turn with `values`, completed at once."""
    state = start(client)
    for trial, value in zip(state["trials"], values, strict=False):
        assert answer(client, state, trial["index"], value=value).is_success
    assert client.post(f"/api/participants/{state['token']}/complete").is_success
    return {**state, "participant": participant(client, state).id}


def row_of(client, state) -> dict:
    """The session's row of the dashboard's table."""
    rows = client.get("/admin/e/demo/participants", headers=BEARER).json()["rows"]
    (row,) = [r for r in rows if r["participant"] == state["participant"]]
    return row


def svgs(page: str) -> list[ET.Element]:
    return [ET.fromstring(svg) for svg in re.findall(r"<svg .*?</svg>", page, re.S)]


def test_the_page_is_behind_the_token(admin_client):
    state = rated(admin_client, [4] * 100)
    path = row_of(admin_client, state)["participant_url"]
    assert path == f"/admin/e/demo/participants/{state['participant']}"
    refused = admin_client.get(path)
    assert refused.status_code == 401 and refused.json()["detail"][0]["loc"] == ["token"]
    wrong = admin_client.get(path, headers={"Authorization": "Bearer " + "x" * len(TOKEN)})
    assert wrong.status_code == 401 and "Participant" not in wrong.text


def test_ratings_by_condition_trials_and_flags(admin_client):
    values = [1, 7, 3, 5, 2, 6] * 20
    state = rated(admin_client, values)
    row = row_of(admin_client, state)
    page = admin_client.get(row["participant_url"], headers=BEARER)
    assert page.status_code == 200 and page.headers["content-type"].startswith("text/html")
    assert f"<h1>Participant {state['participant']} " in page.text
    main = [t for t in state["trials"] if not t.get("practice") and not t.get("catch")]
    (plot,) = svgs(page.text)
    assert plot.get("data-range") == "1 7"  # the demo's 7-point scale
    (trials,) = [g for g in plot.iter(f"{SVG}g") if g.get("class") == "trials"]
    dots = [c for c in trials if c.tag == f"{SVG}circle"]
    assert len(dots) == len(main)  # one dot per main trial
    body = page.text.split('<table class="trials">')[1]
    assert body.count("<tr>") == 1 + len(state["trials"])  # the head and every answered trial
    assert ">812</td>" in body  # each trial's rt (the steps send 812.5 ms)
    # completed the moment it started: faster than its clips play, said among the flags
    flags = page.text.split('id="flags">')[1].split("</ul>")[0]
    assert "faster than its clips play" in flags
    assert admin_client.post(
        "/admin/e/demo/decisions",
        headers=BEARER,
        json={"participant": state["participant"], "decision": "exclude", "reason": "a <b>bot</b>"},
    ).is_success
    again = admin_client.get(row["participant_url"], headers=BEARER).text
    flags = again.split('id="flags">')[1].split("</ul>")[0]
    assert "decision: exclude (a &lt;b&gt;bot&lt;/b&gt;)" in flags  # shown as text, not markup
    assert "left out of the analysis" not in flags  # the decision says why, once


def test_a_participant_of_no_such_number_or_another_study_is_not_found(admin_client):
    state = rated(admin_client, [4] * 100)
    other = start(admin_client, slug="assign-test")
    other["participant"] = participant(admin_client, other).id
    for path in (
        f"/admin/e/demo/participants/{state['participant'] + 1000}",
        f"/admin/e/demo/participants/{other['participant']}",
    ):
        reply = admin_client.get(path, headers=BEARER)
        assert reply.status_code == 404, path
        assert reply.json()["detail"][0]["loc"] == ["participant"]
    bad = admin_client.get("/admin/e/demo/participants/first", headers=BEARER)
    assert bad.status_code == 422


@pytest.mark.slow
def test_the_dashboards_report_draws_on_the_scales_range(admin_client):
    for values in ([1, 2, 3] * 40, [5, 6, 7] * 40, [2, 4, 6] * 40):
        rated(admin_client, values)
    report = admin_client.get("/admin/e/demo/report", headers=BEARER)
    assert report.status_code == 200, report.text[:300]
    figures = svgs(report.text)
    assert figures and all(svg.get("data-range") == "1 7" for svg in figures)
    assert "style=" not in report.text  # nothing inline for the CSP to block
