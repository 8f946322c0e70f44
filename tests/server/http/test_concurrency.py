"""More simultaneous requests than the server has threads and connections: nothing stalls.

A Prolific launch sends hundreds of people at once. One `perceptlab serve` (one process; 20
database threads and as many connections by default, AnyIO's 40 threads) gets 100 first answers
at the same moment, then 100 concurrent replays of one stored answer while a new participant
starts. The old failure was a deadlock broken only by the 30 s pool timeout (HTTP 500 after about
60 s); here every request must succeed, and the whole burst must end well before that timeout
could have fired twice (a liveness bound, not a speed figure: speed is in bench/).
"""

from __future__ import annotations

import asyncio
import time

import httpx
import pytest
from helpers.servers import LiveServer

# `perceptlab serve` in a subprocess; its latencies are its own load's
pytestmark = [pytest.mark.slow, pytest.mark.serial]

BURST = 100
STALL_S = 45  # two 30 s pool timeouts back to back would exceed this; a healthy burst takes ~1 s


@pytest.fixture
def server(database_url, experiments_dir):
    live = LiveServer(database_url, experiments_dir, PERCEPTLAB_RATE_LIMIT_EXEMPT='["127.0.0.1"]')
    live.start()
    yield live
    live.stop()


def _answer(key: str) -> dict:
    return {"trial_index": 0, "value": 4, "rt_ms": 812.0, "plays": 1, "idempotency_key": key}


async def _burst(requests) -> tuple[list[httpx.Response], float]:
    began = time.monotonic()
    replies = await asyncio.gather(*requests)
    return replies, time.monotonic() - began


def test_simultaneous_first_answers_all_stored(server) -> None:
    async def run() -> tuple[list[httpx.Response], float]:
        limits = httpx.Limits(max_connections=BURST * 2, max_keepalive_connections=BURST * 2)
        async with httpx.AsyncClient(base_url=server.url, timeout=120, limits=limits) as client:
            starts, _ = await _burst(
                client.post("/api/e/demo/participants", json={"client_id": f"launch-{n:03d}"})
                for n in range(BURST)
            )
            assert [reply.status_code for reply in starts] == [200] * BURST
            tokens = [reply.json()["token"] for reply in starts]
            return await _burst(
                client.post(f"/api/participants/{token}/responses", json=_answer(f"first-{n:04d}"))
                for n, token in enumerate(tokens)
            )

    replies, elapsed = asyncio.run(run())
    codes = [reply.status_code for reply in replies]
    assert codes == [200] * BURST, {code: codes.count(code) for code in set(codes)}
    assert all(reply.json()["duplicate"] is False for reply in replies)
    assert elapsed < STALL_S, f"the burst took {elapsed:.1f} s"

    exported = server.cli("export", "demo", "--format", "json")
    assert exported.returncode == 0, exported.stderr
    assert exported.stdout.count('"trial": 0') == BURST  # each first answer stored once


def test_concurrent_replays_of_one_answer_and_a_new_start(server) -> None:
    async def run():
        limits = httpx.Limits(max_connections=BURST * 2, max_keepalive_connections=BURST * 2)
        async with httpx.AsyncClient(base_url=server.url, timeout=120, limits=limits) as client:
            start = await client.post("/api/e/demo/participants", json={"client_id": "replayer"})
            token = start.json()["token"]
            url = f"/api/participants/{token}/responses"
            first = await client.post(url, json=_answer("the-one-answer"))
            assert first.status_code == 200, first.text
            replays = [client.post(url, json=_answer("the-one-answer")) for _ in range(BURST)]
            newcomer = client.post("/api/e/demo/participants", json={"client_id": "newcomer"})
            return await _burst([*replays, newcomer])

    replies, elapsed = asyncio.run(run())
    *replays, newcomer = replies
    codes = [reply.status_code for reply in replays]
    assert codes == [200] * BURST, {code: codes.count(code) for code in set(codes)}
    assert all(reply.json()["duplicate"] is True for reply in replays)
    assert newcomer.status_code == 200, newcomer.text
    assert elapsed < STALL_S, f"the burst took {elapsed:.1f} s"
