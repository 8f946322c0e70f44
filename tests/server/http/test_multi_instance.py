"""Two perceptlab instances behind nginx on one PostgreSQL, one SIGKILLed mid-run and restarted.

Simulated participants go through the proxy only. Everything that must be shared is in the
database (assignment's row lock, the start limit, sessions), so: every participant completes,
nothing acknowledged is lost, nothing is stored twice, and the between cells are as balanced as
on one instance.
"""

from __future__ import annotations

import asyncio
import threading
import time
from collections import Counter

import pytest
from helpers.load import check_database, stored_count
from helpers.servers import LoggedServer, Nginx
from perceptlab.server.planning.bots import simulate
from perceptlab.server.store.db import make_engine
from perceptlab.server.store.models import Participant
from sqlalchemy import select

pytestmark = pytest.mark.slow  # two `perceptlab serve` processes behind nginx

PARTICIPANTS, CONCURRENCY, TRIALS = 60, 20, 4
SLUG = "instances-test"


def test_two_instances_one_killed_nothing_lost(postgres_server, experiments_dir, tmp_path):
    from helpers.postgres import fresh_postgres
    from perceptlab.server.store.migrate import upgrade

    url, drop = fresh_postgres(postgres_server)
    upgrade(url)
    engine = make_engine(url)
    first = LoggedServer(url, experiments_dir, tmp_path / "first.log")
    second = LoggedServer(url, experiments_dir, tmp_path / "second.log")
    proxy = Nginx(tmp_path, [first.port, second.port])  # first: it skips where nginx is missing
    first.start()
    second.start()
    result: dict = {}
    done = threading.Event()

    def bots() -> None:
        try:
            run = simulate(
                proxy.url, SLUG, PARTICIPANTS, CONCURRENCY, think_ms=150, deadline_s=120, seed=9,
                keep_records=True,
            )  # fmt: skip
            result.update(asyncio.run(run))
        finally:
            done.set()

    thread = threading.Thread(target=bots)
    thread.start()
    try:
        deadline = time.monotonic() + 60
        while stored_count(engine) < PARTICIPANTS * TRIALS // 3 and not done.is_set():
            assert time.monotonic() < deadline, "the bots stored too little in 60 s"
            time.sleep(0.05)
        assert not done.is_set(), "the run ended before an instance could be killed"
        first.kill()  # SIGKILL: requests in flight on it are cut
        time.sleep(1.0)  # the proxy sends everything to the other instance meanwhile
        first.start()
        thread.join(timeout=150)
        assert not thread.is_alive(), "the bots did not finish"
    finally:
        proxy.stop()
        first.stop()
        second.stop()

    try:
        assert result["errors"] == [], result["errors"]
        assert result["completed"] == PARTICIPANTS
        assert len(result["records"]) == PARTICIPANTS * TRIALS
        assert check_database(engine, result["records"]) == (0, 0)  # lost, duplicated
        assert stored_count(engine) == PARTICIPANTS * TRIALS
        with engine.connect() as connection:
            cells = Counter(
                between["character"] for between in connection.scalars(select(Participant.between))
            )
        assert sum(cells.values()) == PARTICIPANTS
        assert max(cells.values()) - min(cells.values()) <= 1, cells  # as on one instance
        for log in (first.log, second.log):
            assert "Traceback" not in log.read_text(errors="replace")
    finally:
        engine.dispose()
        drop()
