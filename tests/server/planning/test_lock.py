"""The preregistration lock (`perceptlab lock SLUG`): one hash over the design text, analysis
plan and exclusion rules, stored in the database, shown on the dashboard and in every report
(text, JSON, HTML); a report made from a changed plan says so."""

from __future__ import annotations

import hashlib
import json
import os
import subprocess
import sys

import pytest
from fastapi.testclient import TestClient
from helpers.clips import build_design_clips
from helpers.paths import ROOT
from helpers.taking_part import take_part
from perceptlab.server.config import Settings
from perceptlab.server.http.app import create_app
from perceptlab.server.store.db import make_engine
from perceptlab.server.store.models import ExperimentVersion, Preregistration
from sqlalchemy import select
from sqlalchemy.orm import Session

pytestmark = pytest.mark.slow  # each test runs `perceptlab lock` in a subprocess

TOKEN = "t0ken-for-the-lock-tests"
DESIGN = """\
slug: locked
title: Locked study
scale: {type: likert, points: 7}
factors:
  - {name: profile, levels: [model, linear]}
stimuli:
  - {id: m1, file: m1.mp4, levels: {profile: model}}
  - {id: l1, file: l1.mp4, levels: {profile: linear}}
blocks: {repetitions: 2}
clips: {dir: clips, width: 64, height: 48}
analysis: {within: [profile], adjust: bonferroni, posthoc: [profile]}
"""


@pytest.fixture
def folder(tmp_path):
    site = tmp_path / "experiments"
    site.mkdir()
    (site / "locked.yaml").write_text(DESIGN)
    build_design_clips(site / "locked.yaml")
    return site


def _client(sqlite_url, folder) -> TestClient:
    settings = Settings(database_url=sqlite_url, experiments_dir=folder, admin_token=TOKEN)
    return TestClient(create_app(settings), headers={"Authorization": f"Bearer {TOKEN}"})


def _cli(sqlite_url, folder, *args: str) -> subprocess.CompletedProcess:
    env = {**os.environ, "DATABASE_URL": sqlite_url, "PERCEPTLAB_EXPERIMENTS_DIR": str(folder)}
    return subprocess.run(
        [sys.executable, "-m", "perceptlab", *args],
        env=env,
        cwd=ROOT,
        capture_output=True,
        text=True,
        check=False,
    )


def test_a_lock_is_shown_everywhere_and_a_changed_plan_is_named(sqlite_url, folder):
    with _client(sqlite_url, folder) as client:
        for offset in range(4):
            take_part(client, "locked", offset)
        page = client.get("/admin").text
        assert "not preregistered" in page

    locked = _cli(sqlite_url, folder, "lock", "locked")
    assert locked.returncode == 0, locked.stderr
    sha = locked.stdout.split("sha256 ")[1].strip()

    # The hash is the SHA-256 of the canonical JSON of what the database holds for the lock
    engine = make_engine(sqlite_url)
    with Session(engine) as session:
        entry = session.scalar(select(Preregistration))
        version = session.scalar(select(ExperimentVersion))
    engine.dispose()
    assert entry.sha256 == sha and entry.design_text == version.text
    assert entry.plan["analysis"]["adjust"] == "bonferroni"
    assert entry.plan["exclusions"]["require_played"] is True
    parts = {"design_text": version.text, **entry.plan}
    canonical = json.dumps(parts, sort_keys=True, separators=(",", ":"), ensure_ascii=False)
    assert hashlib.sha256(canonical.encode()).hexdigest() == sha

    # Locking the same content again is the same lock
    again = _cli(sqlite_url, folder, "lock", "locked")
    assert again.returncode == 0 and sha in again.stdout

    with _client(sqlite_url, folder) as client:
        assert sha[:12] in client.get("/admin").text
        assert client.get("/admin/e/locked").json()["preregistration"]["matches"] is True
        report = client.get("/admin/e/locked/report").text
        assert f"preregistered: lock {sha[:12]}" in report and "NOT the preregistered" not in report

    text = _cli(sqlite_url, folder, "analyze", "locked")
    assert text.returncode == 0, text.stderr
    assert f"Preregistration: preregistered: lock {sha[:12]}" in text.stdout
    data = json.loads(_cli(sqlite_url, folder, "analyze", "locked", "--format", "json").stdout)
    assert data["meta"]["preregistration"]["sha256"] == sha
    assert data["meta"]["preregistration"]["matches"] is True
    html = _cli(sqlite_url, folder, "analyze", "locked", "--format", "html").stdout
    assert 'id="preregistration"' in html and sha[:12] in html

    # A flag that changes the plan: the report says it does not follow the lock
    holm = _cli(sqlite_url, folder, "analyze", "locked", "--adjust", "holm")
    assert "NOT the preregistered plan: the analysis differ(s)" in holm.stdout
    # A flag that gives the declared value changes nothing
    same = _cli(sqlite_url, folder, "analyze", "locked", "--adjust", "bonferroni")
    assert "NOT the preregistered" not in same.stdout and sha[:12] in same.stdout

    # The design's exclusion rules edited: a new version, whose reports say so
    (folder / "locked.yaml").write_text(
        DESIGN.replace(
            "posthoc: [profile]}", "posthoc: [profile], exclusions: {zero_variance: true}}"
        )
    )
    with _client(sqlite_url, folder) as client:
        summary = client.get("/admin/e/locked").json()["preregistration"]
        assert summary["matches"] is False
        assert summary["changed"] == ["the design text", "the exclusion rules"]
        report = client.get("/admin/e/locked/report").text
        assert "NOT the preregistered plan" in report and 'class="warn"' in report
    check = _cli(sqlite_url, folder, "lock", "locked", "--check")
    assert check.returncode == 1 and "NOT the preregistered plan" in check.stdout
    refused = _cli(sqlite_url, folder, "lock", "locked")
    assert refused.returncode == 1 and "a lock is not replaced" in refused.stderr


def test_a_design_without_an_analysis_cannot_be_locked(sqlite_url, folder):
    (folder / "locked.yaml").write_text(DESIGN.split("analysis:")[0])
    with _client(sqlite_url, folder):
        pass
    done = _cli(sqlite_url, folder, "lock", "locked")
    assert done.returncode == 1 and "declares no analysis" in done.stderr
    unknown = _cli(sqlite_url, folder, "lock", "no-such-study")
    assert unknown.returncode == 1 and "no experiment 'no-such-study'" in unknown.stderr
