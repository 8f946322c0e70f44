"""Load with faults: simulated participants on a 48-trial design while the server is SIGKILLed
twice and restarted, on SQLite and PostgreSQL. Checked in the database against what the bots
were acknowledged: nothing lost, nothing stored twice, every participant completed.

The full size (1,000 participants) is `bench/load.py`; this is the bounded version for the suite.
"""

from __future__ import annotations

import asyncio
import threading
import time

import pytest
from helpers.load import check_database, stored_count
from helpers.servers import LoggedServer
from perceptlab.server.planning.bots import simulate
from perceptlab.server.store.db import make_engine
from sqlalchemy import text
from sqlalchemy.engine import Engine

# `perceptlab serve` in a subprocess, killed and restarted; its latencies are its own load's
pytestmark = [pytest.mark.slow, pytest.mark.serial]

PARTICIPANTS, CONCURRENCY, TRIALS = 30, 15, 48
SLUG = "load-48"


def wait_for_rows(engine: Engine, rows: int, done: threading.Event, limit_s: float = 60) -> None:
    deadline = time.monotonic() + limit_s
    while stored_count(engine) < rows and not done.is_set():
        assert time.monotonic() < deadline, f"fewer than {rows} responses stored in {limit_s} s"
        time.sleep(0.05)


def run_bots(url: str, result: dict, done: threading.Event) -> None:
    try:
        result.update(
            asyncio.run(
                simulate(
                    url, SLUG, PARTICIPANTS, CONCURRENCY, deadline_s=80, seed=6, keep_records=True
                )
            )
        )
    finally:
        done.set()


def test_bots_survive_two_sigkills_with_nothing_lost_or_duplicated(
    database_url, experiments_dir, tmp_path
):
    server = LoggedServer(database_url, experiments_dir, tmp_path / "server.log")
    server.start()
    engine = make_engine(database_url)
    result: dict = {}
    done = threading.Event()
    bots = threading.Thread(target=run_bots, args=(server.url, result, done))
    started = time.monotonic()
    bots.start()
    try:
        for fraction in (0.25, 0.6):  # kill once early and once past the middle
            wait_for_rows(engine, int(fraction * PARTICIPANTS * TRIALS), done)
            assert not done.is_set(), "the run ended before the server could be killed"
            server.kill()
            time.sleep(0.5)  # let the bots meet a closed port for a while
            server.start()
        bots.join(timeout=90)
        assert not bots.is_alive(), "the bots did not finish within 90 s"
    finally:
        server.stop()
    elapsed = time.monotonic() - started
    log = server.log.read_text(errors="replace")

    assert result["errors"] == []
    assert result["completed"] == PARTICIPANTS
    assert result["responses_acknowledged"] == PARTICIPANTS * TRIALS == len(result["records"])
    assert result["retries"] > 0, "the kills should have made the bots retry"
    lost, duplicated = check_database(engine, result["records"])
    assert (lost, duplicated) == (0, 0)
    assert stored_count(engine) == PARTICIPANTS * TRIALS
    with engine.connect() as connection:
        completed = connection.scalar(
            text("select count(*) from participants where completed_at is not null")
        )
    assert completed == PARTICIPANTS
    assert "database is locked" not in log
    assert "Traceback" not in log, log[-3000:]
    engine.dispose()
    print(
        f"{database_url.split(':')[0]}: {result['responses_per_s']} responses/s, "
        f"latency {result['latency_ms']}, {result['retries']} retries, {elapsed:.1f} s"
    )
