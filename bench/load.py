"""Benchmark: N simulated participants on the 48-trial design; prints responses/s, the
p50/p95/p99 latency of saving a response, errors, lost and duplicated, and where the CPU went,
as JSON.

    .venv/bin/python bench/load.py [--database postgresql|sqlite] [--participants 1000]
                                   [--think-ms 4000] [--ramp-s 30] [--window-s 180]
                                   [--workers 1] [--instances 1] [--generators 1] [--kills 0]

Steady state by default: every participant takes part at once (each arrives at a random moment
of the first `--ramp-s` seconds, as a study's participants do), pausing `--think-ms` on average
(uniform between half and one and a half times it) before each answer: a clip of a second or
two, then the rating. No kills. The run ends after `--window-s` seconds (0: once everyone has
completed); the `steady` figures are those of the responses sent after the ramp.

`--instances N` runs N servers (each with `--workers` uvicorn workers) behind Debian's nginx
with the shipped deploy/nginx.conf, all on the one database. `--generators K` splits the
participants over K load-generator processes. `--kills K` SIGKILLs and restarts the (first)
server K times during the run (the fault mode: latencies then include waiting out the
restarts). Loopback only. The database is a new one (PostgreSQL at 127.0.0.1:5432 by default),
dropped at the end. Latency is that of acknowledged responses, retries included.

Everything runs on this machine's cores, so the report says where the CPU went during the run:
the server processes, PostgreSQL's backends for this database, nginx, the load generators, and
the rest of the machine (other work), with the load average before and after.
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
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from harness import (  # noqa: E402
    Nginx,
    ServerProcess,
    audit,
    cpu_of,
    design_folder,
    fresh_database,
    machine_cpu,
    stored_count,
)
from perceptlab.server.planning.bots import simulate  # noqa: E402
from perceptlab.server.store.db import make_engine  # noqa: E402

TRIALS = 48


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--database", choices=["postgresql", "sqlite"], default="postgresql")
    parser.add_argument("--participants", type=int, default=1000)
    parser.add_argument("--think-ms", type=float, default=4000)
    parser.add_argument("--ramp-s", type=float, default=30)
    parser.add_argument("--workers", type=int, default=1)
    parser.add_argument("--instances", type=int, default=1)
    parser.add_argument("--generators", type=int, default=1)
    parser.add_argument("--window-s", type=float, default=180, help="0: until all complete")
    parser.add_argument("--kills", type=int, default=0)
    parser.add_argument("--deadline", type=float, default=3600)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp, design_folder() as folder:
        with fresh_database(args.database, Path(tmp)) as url:
            report = run_load(url, folder, Path(tmp), args)
    print(json.dumps(report, indent=1))
    return 0 if report["lost"] == report["duplicated"] == 0 and report["all_completed"] else 1


def generate(url: str, participants: int, args: argparse.Namespace, seed: int) -> dict:
    """One load generator's share (in its own process when there are several)."""
    cpu = time.process_time()
    result = asyncio.run(
        simulate(
            url,
            "load-48",
            participants,
            participants,  # every participant at once
            think_ms=args.think_ms,
            deadline_s=args.deadline,
            seed=seed,
            keep_records=True,
            ramp_s=args.ramp_s,
            stop_after_s=args.window_s or None,
        )
    )
    result["cpu_s"] = time.process_time() - cpu
    return result


def _generate_in_process(job: tuple[str, int, argparse.Namespace, int]) -> dict:
    return generate(*job)


def run_generators(url: str, args: argparse.Namespace) -> dict:
    shares = [args.participants // args.generators] * args.generators
    shares[0] += args.participants - sum(shares)
    jobs = [(url, share, args, seed + 1) for seed, share in enumerate(shares)]
    if args.generators == 1:
        parts = [generate(*jobs[0])]
    else:
        with multiprocessing.get_context("spawn").Pool(args.generators) as pool:
            parts = pool.map(_generate_in_process, jobs)
    merged = {
        "completed": sum(p["completed"] for p in parts),
        "stopped": sum(p["stopped"] for p in parts),
        "responses_acknowledged": sum(p["responses_acknowledged"] for p in parts),
        "retries": sum(p["retries"] for p in parts),
        "errors": [e for p in parts for e in p["errors"]],
        "records": [r for p in parts for r in p["records"]],
        "generator_cpu_s": sum(p["cpu_s"] for p in parts),
    }
    return merged


def run_load(url: str, folder: Path, tmp: Path, args: argparse.Namespace) -> dict:
    servers = [
        ServerProcess(url, folder, tmp / f"server{i}.log", workers=args.workers)
        for i in range(args.instances)
    ]
    for server in servers:
        server.start()
    proxy = Nginx(tmp, [s.port for s in servers]) if args.instances > 1 else None
    target = proxy.url if proxy else servers[0].url
    engine = make_engine(url)
    result: dict = {}
    done = threading.Event()

    def bots() -> None:
        try:
            result.update(run_generators(target, args))
        finally:
            done.set()

    database = url.rsplit("/", 1)[1].encode()
    groups = {s.process.pid for s in servers}
    proxy_group = proxy.process.pid if proxy else None

    def cpu_now() -> dict[str, float]:
        # A server's workers share its process group; PostgreSQL's backends name the database.
        return {
            "server": cpu_of(lambda _pid, pgrp, _cmd: pgrp in groups),
            "database": cpu_of(
                lambda _pid, _pgrp, cmd: cmd.startswith(b"postgres") and database in cmd
            )
            if args.database == "postgresql"
            else 0.0,
            "proxy": cpu_of(lambda _pid, pgrp, _cmd: pgrp == proxy_group) if proxy else 0.0,
        }

    load_before = [round(x, 2) for x in os.getloadavg()]
    cpu_before, machine_before = cpu_now(), machine_cpu()
    started = time.monotonic()
    thread = threading.Thread(target=bots)
    thread.start()
    total = args.participants * TRIALS
    kills = 0
    cpu_after, machine_after = cpu_before, machine_before
    try:
        for k in range(args.kills):  # evenly spread through the run
            target_count = total * (k + 1) // (args.kills + 1)
            while stored_count(engine) < target_count and not done.is_set():
                time.sleep(0.1)
            if done.is_set():
                break
            servers[0].kill()
            kills += 1
            time.sleep(0.5)
            servers[0].start()
        while thread.is_alive():  # sample the CPU just before the bots finish
            cpu_after, machine_after = cpu_now(), machine_cpu()
            thread.join(timeout=2)
        elapsed = time.monotonic() - started
    finally:
        if proxy:
            proxy.stop()
        for server in servers:
            server.stop()
    load_after = [round(x, 2) for x in os.getloadavg()]
    records = result.pop("records", [])
    checked = audit(engine, records)
    engine.dispose()
    text = "".join(s.log.read_text(errors="replace") for s in servers)
    # Steady state: the responses sent once every participant has arrived (after the ramp),
    # until the window's end.
    end = args.window_s or elapsed
    steady = sorted(r["latency_ms"] for r in records if args.ramp_s <= r["sent_s"] < end)
    latencies = sorted(r["latency_ms"] for r in records)
    used = {name: cpu_after[name] - cpu_before[name] for name in cpu_before}
    used["load_generator"] = result.pop("generator_cpu_s")
    busy = machine_after[0] - machine_before[0]
    used["rest_of_machine"] = max(0.0, busy - sum(used.values()))
    cores = os.cpu_count() or 1
    return {
        "database": args.database,
        "instances": args.instances,
        "workers": args.workers,
        "participants": args.participants,
        "think_ms": args.think_ms,
        "ramp_s": args.ramp_s,
        "generators": args.generators,
        "kills": kills,
        "window_s": args.window_s,
        "elapsed_s": round(elapsed, 1),
        "offered_responses_per_s": round(args.participants / (args.think_ms / 1000), 1),
        "steady": {  # after the ramp, to the window's end
            "responses": len(steady),
            "responses_per_s": round(len(steady) / (end - args.ramp_s), 1),
            "latency_ms": _percentiles(steady),
        },
        "whole_run": {
            "responses": len(latencies),
            "responses_per_s": round(len(latencies) / min(end, elapsed), 1),
            "latency_ms": _percentiles(latencies),
        },
        "completed": result["completed"],
        "stopped_at_window_end": result["stopped"],
        "retries": result["retries"],
        "errors": len(result["errors"]),
        "first_errors": result["errors"][:5],
        **checked,
        # every participant completed, or was still taking part when the window ended
        "all_completed": result["completed"] + result["stopped"] == args.participants
        and result["completed"] == checked["completed_in_db"],
        "database_is_locked_in_log": "database is locked" in text,
        "tracebacks_in_log": text.count("Traceback"),
        # CPU seconds during the run, and in cores (of the machine's `cores`) on average.
        "cpu_s": {name: round(value, 1) for name, value in used.items()},
        "cpu_cores": {name: round(value / elapsed, 2) for name, value in used.items()},
        "cpu_ms_per_response": {
            name: round(1000 * value / max(1, result["responses_acknowledged"]), 2)
            for name, value in used.items()
            if name != "rest_of_machine"
        },
        "machine_cores": cores,
        "machine_busy": round(busy / (machine_after[1] - machine_before[1]), 2),
        "load_average_before": load_before,
        "load_average_after": load_after,
    }


def _percentiles(ordered: list[float]) -> dict[str, float | None]:
    if len(ordered) < 2:
        return {"p50": None, "p95": None, "p99": None, "max": None}
    cuts = statistics.quantiles(ordered, n=100, method="inclusive")
    return {
        "p50": round(cuts[49], 1),
        "p95": round(cuts[94], 1),
        "p99": round(cuts[98], 1),
        "max": round(ordered[-1], 1),
    }


if __name__ == "__main__":
    sys.exit(main())
