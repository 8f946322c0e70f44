"""The clips of adaptive sessions: rendered ahead by real worker processes (at 64 x 48 to be
quick), built offline, rendered by another process, not ready yet; and the answers that follow.
"""

from __future__ import annotations

import asyncio
import time

import pytest
from helpers.adaptive_sessions import (
    answer,
    answered_trials,
    exported,
    run_session,
    site,
    start,
    state_of,
    stimuli_build,
    trial_row,
    two_staircases,
)
from helpers.clips import build_design_clips
from helpers.servers import bots_server
from helpers.taking_part import app_client
from perceptlab.analysis import Staircase
from perceptlab.server.design.adaptive import alternative_make, clip_file
from perceptlab.server.design.loading import load_design
from perceptlab.server.planning.bots import simulate
from perceptlab.server.store.db import make_engine
from perceptlab.server.store.models import Participant, Response
from sqlalchemy import func, select
from sqlalchemy.orm import Session


@pytest.mark.slow
def test_with_rendering_off_the_grid_built_offline_serves_the_same_clips(database_url, tmp_path):
    on, off = site(tmp_path / "on", two_staircases()), site(tmp_path / "off", two_staircases())
    with app_client(database_url, off, render_workers=0) as client:
        refused = client.post("/api/e/stairs/participants", json={"client_id": "x" * 20})
        assert refused.status_code == 403, refused.text
        assert "perceptlab stimuli build" in refused.text
    with Session(make_engine(database_url)) as session:
        assert session.scalar(select(func.count()).select_from(Participant)) == 0

    stimuli_build(off / "stairs.yaml")
    with app_client(database_url, off, render_workers=0) as client:
        run_session(client, database_url, "stairs", seed=11)
    with app_client(database_url, on, render_workers=2) as client:
        run_session(client, database_url, "stairs", seed=11)
    rendered = sorted((on / "clips-stairs" / "adaptive").glob("*.mp4"))
    assert rendered
    for clip in rendered:  # on demand, the bytes of the offline build
        assert clip.read_bytes() == (off / "clips-stairs" / "adaptive" / clip.name).read_bytes()

    # A grid clip gone while a session runs: its state says so rather than "retry".
    with app_client(database_url, off, render_workers=0) as client:
        token = start(client, "stairs", "g" * 20)["token"]
        for alternative in trial_row(database_url, token, 0).alternatives:
            (off / "clips-stairs" / alternative["file"]).unlink()
        gone = client.get(f"/api/participants/{token}")
        assert gone.status_code == 404, gone.text
        assert "not built and rendering is off" in gone.json()["detail"][0]["msg"]


RATING = """slug: rating
title: Rating beside an adaptive design
scale: {type: likert, points: 7}
clips: {dir: clips-rating, fps: 30, width: 64, height: 48}
stimuli:
  - {id: s1, file: s1.mp4, make: {model: placeholder}}
  - {id: s2, file: s2.mp4, make: {model: placeholder}}
"""


@pytest.mark.slow
def test_rating_answers_after_adaptive_ones_on_the_same_connection_are_stored(
    database_url, tmp_path
):
    """The adaptive save turns its pooled connection's autocommit off for its transaction: the
    pool must give it back in autocommit, or the next one-statement save would be rolled back."""
    folder = site(tmp_path, two_staircases(), RATING)
    build_design_clips(folder / "rating.yaml")
    with app_client(database_url, folder, render_workers=2, db_threads=1) as client:
        token = start(client, "stairs", "a" * 20)["token"]
        assert answer(client, token, 0, 1).status_code == 200
        rating = client.post("/api/e/rating/participants", json={"client_id": "r" * 20}).json()
        for index in (0, 1):  # the first through the checked path, the second the fast one
            assert answer(client, rating["token"], index, 4).status_code == 200
            assert answer(client, token, index + 1, 2).status_code == 200
    with Session(make_engine(database_url)) as session:
        assert session.scalar(select(func.count()).select_from(Response)) == 5


@pytest.mark.slow
def test_a_clip_another_server_process_rendered_is_served_here(sqlite_url, tmp_path):
    folder = site(tmp_path, two_staircases())
    with (
        app_client(sqlite_url, folder, render_workers=0) as other,
        app_client(sqlite_url, folder, render_workers=2) as renderer,
    ):
        state = start(renderer, "stairs", "b" * 20)
        for url in state["trials"][0]["clip_urls"]:  # missing when `other` loaded the design
            assert other.get(url).status_code == 200


@pytest.mark.slow
def test_the_clips_the_next_trial_may_play_are_rendered_before_it_is_asked_for(
    sqlite_url, tmp_path
):
    folder = site(tmp_path, two_staircases())
    design = load_design(folder / "stairs.yaml", check_files=False).design
    procedures = {procedure.name: procedure for procedure in design.adaptive.procedures}
    clips = folder / "clips-stairs"
    with app_client(sqlite_url, folder, render_workers=2) as client:
        token = start(client, "stairs", "p" * 20)["token"]
        for index in range(3):
            assert answer(client, token, index, 1 + index % 2).status_code == 200
        # Trial 3 is created, not asked for: its clips, and those of every trial that can
        # follow it, are rendered ahead all the same.
        rows = answered_trials(sqlite_url, token)
        due = rows[-1][0]
        expected = []
        for name, procedure in procedures.items():
            stair = Staircase(
                grid=range(7, 14),
                up=1,
                steps=[2, 1],
                stop_reversals=4,
                stop_trials=9,
                start=procedure.start,
                down=procedure.down,
            )
            for trial, value in rows[:-1]:
                if trial.procedure == name:
                    chosen = trial.alternatives[0 if (value == 1) == (trial.order == "ab") else 1]
                    stair.update(chosen["name"] == "shorter")
            values = [stair.value] + (list(stair.candidates) if name == due.procedure else [])
            for x in values:
                for alternative in procedure.alternatives:
                    make = alternative_make(procedure, alternative, x)
                    expected.append(clips / clip_file(make, design.clips))
        assert len(expected) >= 6
        deadline = time.monotonic() + 20
        while not all(path.is_file() for path in expected) and time.monotonic() < deadline:
            time.sleep(0.1)
        assert [path for path in expected if not path.is_file()] == []


@pytest.mark.slow
def test_clips_not_ready_are_answered_retry_and_the_start_resumed(
    sqlite_url, tmp_path, monkeypatch
):
    """With no time to wait, a state whose clips are still rendering is a 503 saying so; a
    start carrying the page's resume secret is too (its retry resumes the same session), a start
    without one is answered with the trial's clips not named yet (the secret is in that reply)."""
    from perceptlab.server.catalog import adaptive_clips

    monkeypatch.setattr(adaptive_clips, "WAIT_S", 0.0)
    folder = site(tmp_path, two_staircases())
    with app_client(sqlite_url, folder, render_workers=1) as client:
        body = {"client_id": "w" * 20, "resume_secret": "s" * 22}
        first = client.post("/api/e/stairs/participants", json=body)
        assert first.status_code == 503, first.text
        assert first.headers["Retry-After"] == "1"
        assert first.json()["detail"][0]["msg"] == "the next clips are being prepared"
        bare = client.post("/api/e/stairs/participants", json={"client_id": "v" * 20})
        assert bare.status_code == 200 and bare.json()["resume_secret"]
        assert bare.json()["trials"][0]["clip_urls"] is not None
        monkeypatch.setattr(adaptive_clips, "WAIT_S", 10.0)
        resumed = client.post("/api/e/stairs/participants", json=body).json()
        assert "missing" not in " ".join(resumed["trials"][0]["clip_urls"])
        later = state_of(client, bare.json()["token"])["trials"][0]["clip_urls"]
        assert "missing" not in " ".join(later) and len(later) == 2
    with Session(make_engine(sqlite_url)) as session:
        assert session.scalar(select(func.count()).select_from(Participant)) == 2


@pytest.mark.slow
def test_simulated_participants_run_adaptive_sessions_to_their_end(sqlite_url, tmp_path):
    folder = site(tmp_path, two_staircases())
    with bots_server(sqlite_url, folder) as server:
        summary = asyncio.run(simulate(server.url, "stairs", 3, 3, seed=4, deadline_s=60))
    assert summary["completed"] == 3, summary
    rows = exported(sqlite_url, "stairs")
    per_session = {row["participant"] for row in rows}
    assert len(per_session) == 3 and all(row["procedure"] for row in rows)
