"""Simulated participants (`server/planning/bots.py`) against a real server: valid ratings on each
kind of scale, whole sessions stored, and clear failures for an unknown experiment or a server
that never answers."""

from __future__ import annotations

import asyncio
import csv
import io
import random
import time

import httpx
import pytest
from helpers.servers import LiveServer, free_port
from perceptlab.server.planning.bots import DeadlineReached, Refused, rating, simulate
from perceptlab.server.store.db import make_engine
from perceptlab.server.store.models import Response
from sqlalchemy import distinct, func, select


@pytest.mark.parametrize(
    "scale",
    [
        {"type": "likert", "points": 7},
        {"type": "likert", "points": 2},
        {"type": "slider", "min": 0, "max": 100, "step": 1},
        {"type": "slider", "min": -5, "max": 5, "step": 3},
    ],
)
def test_ratings_lie_on_the_scale(scale):
    rng = random.Random(0)
    values = {rating(scale, rng) for _ in range(2000)}
    if scale["type"] == "likert":
        assert values == set(range(1, scale["points"] + 1))
    else:
        low, step = scale["min"], scale["step"]
        assert all(scale["min"] <= v <= scale["max"] for v in values)
        assert all((v - low) % step == 0 for v in values)
        assert min(values) == low


def test_bots_complete_sessions_that_the_export_shows(live_server):
    summary = asyncio.run(simulate(live_server.url, "slider-test", 3, 2, seed=5, keep_records=True))
    assert summary["errors"] == [] and summary["completed"] == 3
    assert summary["responses_acknowledged"] == summary["responses_sent"] == 3 * 4
    rows = list(csv.DictReader(io.StringIO(live_server.cli("export", "slider-test").stdout)))
    assert len(rows) == 12 and len({row["participant"] for row in rows}) == 3
    assert sorted(float(row["response"]) for row in rows) == sorted(
        record["value"] for record in summary["records"]
    )
    again = asyncio.run(simulate(live_server.url, "slider-test", 3, 2, seed=5))
    assert again["completed"] == 3  # the same seed gives the same client ids: sessions resume


def test_an_unknown_experiment_is_refused_at_once(live_server):
    with pytest.raises(Refused, match="404"):
        asyncio.run(simulate(live_server.url, "no-such-study", 1, 1))


@pytest.mark.slow
def test_a_server_that_never_answers_ends_at_the_deadline():
    started = time.monotonic()
    with pytest.raises(DeadlineReached):
        asyncio.run(simulate(f"http://127.0.0.1:{free_port()}", "demo", 1, 1, deadline_s=2))
    assert time.monotonic() - started < 6


TWO_POINTS = """\
slug: sim-versions
title: Simulated versions
scale: {type: likert, points: 2}
factors:
  - {name: profile, levels: [model, linear, ease]}
stimuli:
  - {id: s-model, file: s-model.mp4, levels: {profile: model}}
  - {id: s-linear, file: s-linear.mp4, levels: {profile: linear}}
  - {id: s-ease, file: s-ease.mp4, levels: {profile: ease}}
blocks: {repetitions: 4}
clips: {dir: CLIPS}
"""


def _answering(database_url: str) -> int:
    """How many participants have a stored response."""
    engine = make_engine(database_url)
    try:
        with engine.connect() as connection:
            return connection.scalar(select(func.count(distinct(Response.participant_id))))
    finally:
        engine.dispose()


@pytest.mark.slow
def test_resumed_bots_rate_on_their_own_version_after_an_edit(
    sqlite_url, experiments_dir, tmp_path
):
    """Bots start on a 2-point scale and are cut off by the server going down; the design is
    edited to 9 points; the same bots resume and must rate on 2 points (the server refuses 3..9
    for their version), so every session completes with ratings of 1 or 2 only."""
    folder = tmp_path / "experiments"
    folder.mkdir()
    design = folder / "sim-versions.yaml"
    design.write_text(TWO_POINTS.replace("CLIPS", str(experiments_dir / "clips" / "prolific-test")))
    server = LiveServer(sqlite_url, folder)
    server.start()

    async def cut_off() -> dict:
        run = asyncio.create_task(
            simulate(server.url, "sim-versions", 2, 2, think_ms=150, deadline_s=2.5, seed=9)
        )
        while not run.done() and _answering(sqlite_url) < 2:  # both sessions have begun
            await asyncio.sleep(0.05)
        await asyncio.to_thread(server.stop)
        return await run

    try:
        first = asyncio.run(cut_off())
        assert first["completed"] == 0 and 0 < first["responses_acknowledged"] < 2 * 12, first
        design.write_text(design.read_text().replace("points: 2", "points: 9"))
        server.start()
        served = httpx.get(f"{server.url}/api/e/sim-versions/config").json()
        assert (served["version"], served["scale"]["points"]) == (2, 9)
        again = asyncio.run(simulate(server.url, "sim-versions", 2, 2, seed=9))
        assert again["errors"] == [] and again["completed"] == 2, again
        rows = list(csv.DictReader(io.StringIO(server.cli("export", "sim-versions").stdout)))
    finally:
        server.stop()
    assert len(rows) == 2 * 12 and {row["version"] for row in rows} == {"1"}
    assert {float(row["response"]) for row in rows} <= {1.0, 2.0}
