"""Pilot sessions: started from the pilot link, marked, and left out of quotas, cell balance,
exports and analyses unless asked for (`--include-pilot`, `?include_pilot=true`)."""

from __future__ import annotations

import csv
import io
import os
import subprocess
import sys

import pytest
from helpers.paths import ROOT
from helpers.taking_part import answer_all, app_client, finish, participant, started
from perceptlab.server.data.export import export_rows
from perceptlab.server.participation.assignment import places
from perceptlab.server.review.dashboard import summary
from perceptlab.server.review.exclusions import screened_data
from perceptlab.server.review.roster import roster
from perceptlab.server.store.models import Experiment
from sqlalchemy import select

TOKEN = "t0ken-for-the-pilot-tests"
PLAYED = "2026-12-14T10:00:00Z"


def answer_and_finish(client, state: dict, value: int = 4) -> None:
    # A clip that played to its end (the exclusion rules keep the session), then the completion.
    answer_all(client, state, value, rt_ms=700, rating_enabled_at=PLAYED)
    assert finish(client, state).is_success


def perceptlab(*args: str, database_url: str, experiments=None) -> subprocess.CompletedProcess:
    env = {**os.environ, "DATABASE_URL": database_url}
    if experiments is not None:
        env["PERCEPTLAB_EXPERIMENTS_DIR"] = str(experiments)
    return subprocess.run(
        [sys.executable, "-m", "perceptlab", *args],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
        check=False,
        timeout=300,
    )


@pytest.mark.slow
def test_pilot_sessions_are_absent_from_exports_and_analyses_by_default(
    database_url, experiments_dir
):
    with app_client(database_url, experiments_dir, admin_token=TOKEN) as client:
        real = started(client, "demo")
        answer_and_finish(client, real, value=3)
        pilot = started(client, "demo", pilot=True)
        answer_and_finish(client, pilot, value=6)
        pilot_id, real_id = participant(client, pilot).id, participant(client, real).id
        assert participant(client, pilot).pilot and not participant(client, real).pilot
        with client.app.state.db.sessions() as session:
            _, rows = export_rows(session, "demo")
            _, with_pilots = export_rows(session, "demo", include_pilot=True)
            screened = screened_data(session, "demo")
            screened_all = screened_data(session, "demo", include_pilot=True)
        assert {row["participant"] for row in rows} == {real_id}
        assert {row["participant"] for row in with_pilots} == {real_id, pilot_id}
        assert all(row["pilot"] for row in with_pilots if row["participant"] == pilot_id)
        assert set(screened.data["participant"]) == {real_id}
        assert set(screened_all.data["participant"]) == {real_id, pilot_id}
        # The dashboard's downloads follow the same default.
        bearer = {"Authorization": f"Bearer {TOKEN}"}
        default = client.get("/admin/e/demo/export.csv", headers=bearer).text
        asked = client.get("/admin/e/demo/export.csv?include_pilot=true", headers=bearer).text
        people = {int(r["participant"]) for r in csv.DictReader(io.StringIO(default))}
        everyone = {int(r["participant"]) for r in csv.DictReader(io.StringIO(asked))}
        assert (people, everyone) == ({real_id}, {real_id, pilot_id})
        # The dashboard's rows show the pilot, marked (the page puts it in a table apart).
        with client.app.state.db.sessions() as session:
            marked = {
                r["participant"]: r["pilot"]
                for r in roster(session, client.app.state.registry, "demo")["rows"]
            }
        assert marked == {real_id: False, pilot_id: True}
    # The command line: `export` leaves pilots out, `--include-pilot` adds them.
    plain = perceptlab("export", "demo", database_url=database_url)
    added = perceptlab("export", "demo", "--include-pilot", database_url=database_url)
    assert plain.returncode == 0 and added.returncode == 0, plain.stderr + added.stderr
    counted = [
        {int(r["participant"]) for r in csv.DictReader(io.StringIO(out.stdout))}
        for out in (plain, added)
    ]
    assert counted == [{real_id}, {real_id, pilot_id}]


@pytest.mark.slow
def test_the_dashboard_report_analyses_pilots_only_on_demand(database_url, experiments_dir):
    with app_client(database_url, experiments_dir, admin_token=TOKEN) as client:
        for value in (2, 5):
            answer_and_finish(client, started(client, "demo"), value=value)
        answer_and_finish(client, started(client, "demo", pilot=True), value=7)
        bearer = {"Authorization": f"Bearer {TOKEN}"}
        plain = client.get("/admin/e/demo/report", headers=bearer)
        asked = client.get("/admin/e/demo/report?include_pilot=true", headers=bearer)
    assert plain.status_code == 200 and asked.status_code == 200
    assert ", 2 participants," in plain.text and ", 3 participants," in asked.text


def test_pilot_sessions_take_no_place_in_the_cells(database_url, experiments_dir):
    """assign-test: three between cells with a quota of 20 each."""
    with app_client(database_url, experiments_dir) as client:
        for _ in range(4):
            started(client, "assign-test", pilot=True)
        real = started(client, "assign-test")
        registry = client.app.state.registry
        with client.app.state.db.sessions() as session:
            experiment_id = session.scalar(
                select(Experiment.id).where(Experiment.slug == "assign-test")
            )
            taken = places(session, registry.get("assign-test").design, experiment_id)
            figures = summary(session, registry, "assign-test")
        assert sum(taken.values()) == 1  # the real session only
        assert dict(taken) == {tuple(sorted(participant(client, real).between.items())): 1}
        assert figures.pilots == 4 and figures.started == 1
        assert sum(cell.in_progress for cell in figures.cells) == 1


@pytest.mark.slow
def test_pilot_url_prints_the_link(tmp_path, experiments_dir, sqlite_url):
    done = perceptlab(
        "pilot-url",
        "demo",
        "--url",
        "https://lab.example.org/",
        database_url=sqlite_url,
        experiments=experiments_dir,
    )
    assert done.returncode == 0, done.stderr
    assert done.stdout == "https://lab.example.org/e/demo?pilot=1\n"
    unknown = perceptlab("pilot-url", "nope", database_url=sqlite_url, experiments=experiments_dir)
    assert unknown.returncode == 1
    assert "no design with slug 'nope'" in unknown.stderr


def test_the_psych_ds_tables_leave_pilots_out_unless_asked_and_carry_decisions(
    database_url, experiments_dir
):
    from perceptlab.server.data.psychds import tables
    from perceptlab.server.review.decisions import decide

    with app_client(database_url, experiments_dir, admin_token=TOKEN) as client:
        real = started(client, "demo")
        answer_and_finish(client, real, value=3)
        pilot = started(client, "demo", pilot=True)
        sent = client.post(f"/api/participants/{pilot['token']}/events", json={"kind": "blur"})
        assert sent.status_code == 204, sent.text
        answer_and_finish(client, pilot, value=6)
        pilot_id, real_id = participant(client, pilot).id, participant(client, real).id
        with client.app.state.db.sessions() as session:
            decide(session, "demo", real_id, "exclude", "said the sound was off")
            session.commit()
            default = {t.name: t for t in tables(session, "demo")}
            asked = {t.name: t for t in tables(session, "demo", include_pilot=True)}
        for name in ("responses", "trials", "participants"):
            assert {r["participant"] for r in default[name].rows} == {real_id}, name
            assert {r["participant"] for r in asked[name].rows} == {real_id, pilot_id}, name
        assert pilot_id not in {r["participant"] for r in default["events"].rows}
        assert pilot_id in {r["participant"] for r in asked["events"].rows}
        (row,) = default["participants"].rows
        assert (row["decision"], row["decision_reason"]) == ("exclude", "said the sound was off")
