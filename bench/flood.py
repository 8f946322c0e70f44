"""Benchmark: one participant token floods events and heartbeats from 16 threads for 30 s while
other participants save answers; prints the other participants' save p50 during the flood
against the idle phases before and after it in the same run (the ratio; goal <= 1.5), how the
flood was answered (how many 429s), and the rows and bytes it added, as JSON.

    .venv/bin/python bench/flood.py [--database sqlite|postgresql] [--threads 16] [--flood-s 30]
                                    [--idle-s 15] [--savers 5] [--think-ms 100]
                                    [--detail-chars 1900]

One `perceptlab serve` worker on loopback on a new database, the 48-trial design. `--savers`
honest participants at a time answer their trials in order (an answer, then `--think-ms`), the
whole run long: an idle phase, the flood, another idle phase (after a warm-up not counted). The
flood runs in a process of its own (`--threads` threads, each with one kept-alive connection,
sending events with a detail of `--detail-chars` characters and heartbeats, alternately, as fast
as the server answers, never waiting out a Retry-After), so it does not share the savers' CPU
time or interpreter lock; the machine's two cores it does share, as an attacker on the same host
would. Rows and bytes: the event rows the flood added, and the bytes of their details.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import multiprocessing
import os
import statistics
import sys
import tempfile
import threading
import time
import uuid
from collections import Counter
from pathlib import Path

import httpx

sys.path.insert(0, str(Path(__file__).resolve().parent))

from harness import ServerProcess, design_folder, fresh_database  # noqa: E402
from sqlalchemy import create_engine, text  # noqa: E402

SLUG, TRIALS = "load-48", 48
GOAL = 1.5
WARMUP_S = 3.0


def start_participants(url: str, count: int) -> list[str]:
    tokens = []
    with httpx.Client(timeout=30) as client:
        for _ in range(count):
            reply = client.post(
                f"{url}/api/e/{SLUG}/participants", json={"client_id": uuid.uuid4().hex}
            )
            reply.raise_for_status()
            tokens.append(reply.json()["token"])
    return tokens


def flood(url: str, token: str, threads: int, seconds: float, detail_chars: int) -> dict:
    """`threads` threads sending the token's events and heartbeats for `seconds`: the replies'
    statuses by kind of call, and the Retry-After values seen."""
    counts: Counter[str] = Counter()
    retry_after: Counter[str] = Counter()
    lock = threading.Lock()
    deadline = time.monotonic() + seconds
    detail = {"note": "x" * detail_chars}

    def hammer(n: int) -> None:
        mine: Counter[str] = Counter()
        waits: Counter[str] = Counter()
        with httpx.Client(timeout=30) as client:
            i = n
            while time.monotonic() < deadline:
                if i % 2:
                    path, body = "heartbeat", None
                else:
                    path, body = "events", {"kind": "focus_lost", "detail": detail}
                try:
                    reply = client.post(f"{url}/api/participants/{token}/{path}", json=body)
                    mine[f"{path} {reply.status_code}"] += 1
                    if reply.status_code == 429:
                        waits[reply.headers.get("retry-after", "none")] += 1
                except httpx.HTTPError as error:
                    mine[f"{path} {type(error).__name__}"] += 1
                i += 1
        with lock:
            counts.update(mine)
            retry_after.update(waits)

    workers = [threading.Thread(target=hammer, args=(n,)) for n in range(threads)]
    for worker in workers:
        worker.start()
    for worker in workers:
        worker.join()
    return {"replies": dict(sorted(counts.items())), "retry_after_s": dict(retry_after)}


def _flood_in_process(args: tuple, out: multiprocessing.Queue) -> None:
    out.put(flood(*args))


async def save_answers(
    url: str, queues: list[list[str]], think_s: float, until: float
) -> list[tuple[float, float]]:
    """Each saver answers its participants' trials in order until `until` (monotonic):
    (time sent, latency ms) of every acknowledged save."""
    saves: list[tuple[float, float]] = []

    async def saver(tokens: list[str], client: httpx.AsyncClient) -> None:
        for token in tokens:
            for index in range(TRIALS):
                if time.monotonic() >= until:
                    return
                body = {
                    "trial_index": index,
                    "value": 50.0,
                    "rt_ms": 800.0,
                    "plays": 1,
                    "idempotency_key": uuid.uuid4().hex,
                }
                sent = time.monotonic()
                reply = await client.post(f"{url}/api/participants/{token}/responses", json=body)
                reply.raise_for_status()
                saves.append((sent, (time.monotonic() - sent) * 1000))
                await asyncio.sleep(think_s)
        raise RuntimeError("a saver ran out of participants: start more")

    limits = httpx.Limits(max_connections=len(queues))
    async with httpx.AsyncClient(limits=limits, timeout=30) as client:
        await asyncio.gather(*(saver(tokens, client) for tokens in queues))
    return saves


def events_stored(url: str) -> tuple[int, int]:
    """Event rows, and the bytes of their details as stored text (most of a flooded row: the
    database's own file sizes move in pages and WAL segments, not rows)."""
    engine = create_engine(url)
    with engine.connect() as connection:
        rows, size = connection.execute(
            text("select count(*), coalesce(sum(length(cast(detail as text))), 0) from events")
        ).one()
    engine.dispose()
    return int(rows), int(size)


def percentile(values: list[float], q: int) -> float:
    return statistics.quantiles(values, n=100, method="inclusive")[q - 1]


def run(args: argparse.Namespace, url: str, folder: Path, tmp: Path) -> dict:
    server = ServerProcess(url, folder, tmp / "server.log")
    server.start()
    try:
        total_s = WARMUP_S + 2 * args.idle_s + args.flood_s
        per_saver = int(total_s / (args.think_ms / 1000 + 0.002) / TRIALS) + 2
        tokens = start_participants(server.url, args.savers * per_saver)
        flooder = start_participants(server.url, 1)[0]
        queues = [tokens[s :: args.savers] for s in range(args.savers)]
        began = time.monotonic()
        flood_from = began + WARMUP_S + args.idle_s
        flood_to = flood_from + args.flood_s
        found: dict = {}

        def attack() -> None:
            time.sleep(max(0.0, flood_from - time.monotonic()))
            found["rows_before"], found["bytes_before"] = events_stored(url)
            spawn = multiprocessing.get_context("spawn")  # not a fork of a threaded process
            out = spawn.Queue()
            job = (server.url, flooder, args.threads, args.flood_s, args.detail_chars)
            process = spawn.Process(target=_flood_in_process, args=(job, out))
            process.start()
            found["flood"] = out.get()
            process.join()
            found["rows_after"], found["bytes_after"] = events_stored(url)

        attacker = threading.Thread(target=attack)
        load_before = [round(x, 2) for x in os.getloadavg()]
        attacker.start()
        saves = asyncio.run(save_answers(server.url, queues, args.think_ms / 1000, began + total_s))
        attacker.join()
        load_after = [round(x, 2) for x in os.getloadavg()]
    finally:
        server.stop()
    idle = [ms for at, ms in saves if at >= began + WARMUP_S and not flood_from <= at < flood_to]
    during = [ms for at, ms in saves if flood_from <= at < flood_to]
    replies = found["flood"]["replies"]
    flood_requests = sum(replies.values())
    refused = sum(n for key, n in replies.items() if key.endswith(" 429"))
    p50_idle, p50_flood = statistics.median(idle), statistics.median(during)
    return {
        "database": args.database,
        "threads": args.threads,
        "flood_s": args.flood_s,
        "savers": args.savers,
        "saves_idle": len(idle),
        "saves_during_flood": len(during),
        "save_p50_ms_idle": round(p50_idle, 2),
        "save_p50_ms_flood": round(p50_flood, 2),
        "save_p95_ms_idle": round(percentile(idle, 95), 2),
        "save_p95_ms_flood": round(percentile(during, 95), 2),
        "p50_ratio_flood_to_idle": round(p50_flood / p50_idle, 3),
        "goal": GOAL,
        "flood_requests": flood_requests,
        "flood_requests_per_s": round(flood_requests / args.flood_s, 1),
        "flood_answered_429": refused,
        "flood_replies": replies,
        "retry_after_s": found["flood"]["retry_after_s"],
        "event_rows_added": found["rows_after"] - found["rows_before"],
        "event_detail_bytes_added": found["bytes_after"] - found["bytes_before"],
        "load_average_before": load_before,
        "load_average_after": load_after,
    }


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--database", choices=["postgresql", "sqlite"], default="sqlite")
    parser.add_argument("--threads", type=int, default=16)
    parser.add_argument("--flood-s", type=float, default=30)
    parser.add_argument("--idle-s", type=float, default=15, help="before and after the flood")
    parser.add_argument("--savers", type=int, default=5, help="participants answering at once")
    parser.add_argument("--think-ms", type=float, default=100)
    parser.add_argument("--detail-chars", type=int, default=1900, help="of each flood event")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp, design_folder() as folder:
        with fresh_database(args.database, Path(tmp)) as url:
            report = run(args, url, folder, Path(tmp))
    print(json.dumps(report, indent=1))
    print(
        f"save p50 during the flood / idle: {report['p50_ratio_flood_to_idle']:.2f} "
        f"({report['save_p50_ms_flood']} ms / {report['save_p50_ms_idle']} ms; goal <= {GOAL}); "
        f"{report['flood_answered_429']} of {report['flood_requests']} flood requests answered "
        f"429; {report['event_rows_added']} event rows, {report['event_detail_bytes_added']} bytes "
        f"of detail added, on {args.database}"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
