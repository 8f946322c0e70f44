"""Benchmark: the server's CPU per stored trial, and what a start costs against a trial.

    .venv/bin/python bench/cpu.py [--database postgresql|sqlite] [--in-flight 10 50]
                                  [--rounds 6] [--round-s 15] [--no-events]
                                  [--baseline CHECKOUT] [--profile FILE]

One perceptlab server (`perceptlab serve`, one uvicorn process) on loopback and one asyncio
httpx client, as in the peers benchmark: N participants in flight at once, each starting
(`POST /api/e/load-48/participants`), answering its 48 trials one after another with no think
time and completing (`POST .../complete`); a participant that completes is replaced by a new
one. Each does what the page sends (as `bench/peers/protocols.py` does): the page and the start
(timed together as the start), then per trial the answer carrying the `played` event, and the
completion (a `--baseline` checkout from before that gets its own page's protocol,
`--baseline-page separate`: a heartbeat after the start, and per trial the event alone, then the
answer); `--no-events` sends only the start, the answers and the completion. The run is cut
into rounds of `--round-s` seconds (one warm-up round first, not counted); per round it counts
the trials acknowledged and the server process's CPU (user + system, from /proc), and prints,
per number in flight, the medians over the rounds of:

- `server_cpu_ms_per_trial`: the server's CPU per stored trial, its share of the starts and
  completions included (issue 26's goal: at most 1.75 ms on PostgreSQL);
- `trials_per_s`, the p50 and p99 of a trial, the p50 of a start (its reply carries the 48
  trials) and `start_over_trial_p50` (goal: at most 3);
- PostgreSQL's CPU per trial (the backends of the server's database).

`--baseline CHECKOUT` also serves another checkout of the repository (`git worktree add
--detach /tmp/base COMMIT`), on a database of its own, through `bench/checkout.py`: the rounds
alternate between the two servers (each stops where it was and goes on in its next round), so
both see the same background load, and the report gives each one's medians and the median of
the rounds' ratios. At the end every trial acknowledged is counted in each database
(`stored_in_db` must equal `acknowledged`). `--profile FILE` serves this checkout under
`bench/profiled.py` (cProfile on every thread) and writes its statistics to FILE.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import os
import statistics
import sys
import tempfile
import time
import uuid
from contextlib import ExitStack
from dataclasses import dataclass, field
from pathlib import Path

import httpx

sys.path.insert(0, str(Path(__file__).resolve().parent))

from harness import (  # noqa: E402
    ServerProcess,
    analyze,
    cpu_of,
    design_folder,
    fresh_database,
    stored_count,
)
from perceptlab.server.store.db import make_engine  # noqa: E402

SLUG, TRIALS = "load-48", 48


@dataclass
class Slot:
    """One participant in flight: its token and the trial it answers next (None: none yet)."""

    token: str | None = None
    index: int = 0


@dataclass
class Tally:
    """What one round did: latencies (ms) of each kind of request."""

    trials: list[float] = field(default_factory=list)
    starts: list[float] = field(default_factory=list)
    completes: list[float] = field(default_factory=list)


@dataclass
class Target:
    """A server under test: its process, database and participants in flight."""

    name: str
    server: ServerProcess
    database_url: str
    slots: list[Slot] = field(default_factory=list)
    rounds: list[tuple] = field(default_factory=list)
    acknowledged: int = 0
    # This checkout's page: the trial's `played` event carried by its answer and no heartbeat
    # right after the start; False: an older page's (the event alone before the answer, and a
    # heartbeat at once), as `--baseline-page separate` serves a checkout from before that.
    carried: bool = True

    def cpu(self) -> float:
        group = self.server.process.pid
        return cpu_of(lambda _pid, pgrp, _cmd: pgrp == group)

    def database_cpu(self) -> float:
        if not self.database_url.startswith("postgresql"):
            return 0.0
        name = self.database_url.rsplit("/", 1)[1].encode()
        return cpu_of(lambda _p, _g, cmd: cmd.startswith(b"postgres") and name in cmd)


async def timed(tally: list[float], request) -> httpx.Response:
    began = time.perf_counter()
    reply = await request
    reply.raise_for_status()
    tally.append((time.perf_counter() - began) * 1000)
    return reply


async def start(
    client: httpx.AsyncClient, url: str, tally: Tally, events: bool, carried: bool
) -> str:
    """A new participant's token; with `events`, as the page starts: the page and the start
    (and an older page's first heartbeat), timed together."""
    began = time.perf_counter()
    if events:
        (await client.get(f"{url}/e/{SLUG}")).raise_for_status()
    sent = {"client_id": uuid.uuid4().hex, "resume_secret": uuid.uuid4().hex * 2}
    reply = await client.post(f"{url}/api/e/{SLUG}/participants", json=sent)
    reply.raise_for_status()
    token = reply.json()["token"]
    if events and not carried:
        (await client.post(f"{url}/api/participants/{token}/heartbeat")).raise_for_status()
    tally.starts.append((time.perf_counter() - began) * 1000)
    return token


async def take_part(
    client: httpx.AsyncClient, target: Target, slot: Slot, stop, tally: Tally, events: bool
):
    """Go on with this slot's participant (then new ones) until `stop` is set; the request
    under way is finished first."""
    url = target.server.url
    while not stop.is_set():
        if slot.token is None:
            slot.token = await start(client, url, tally, events, target.carried)
            slot.index = 0
        elif slot.index < TRIALS:
            began, token = time.perf_counter(), slot.token
            event = {"kind": "played", "detail": {"plays": 1}, "trial_index": slot.index}
            if events and not target.carried:  # an older page: the event alone, then the answer
                reply = await client.post(f"{url}/api/participants/{token}/events", json=event)
                reply.raise_for_status()
            body = {
                "trial_index": slot.index,
                "value": 50.0,
                "rt_ms": 800.0,
                "plays": 1,
                "idempotency_key": uuid.uuid4().hex,
            }
            if events and target.carried:  # the page's event rides on the answer
                body["events"] = [event]
            reply = await client.post(f"{url}/api/participants/{token}/responses", json=body)
            reply.raise_for_status()
            tally.trials.append((time.perf_counter() - began) * 1000)
            slot.index += 1
            target.acknowledged += 1
        else:
            request = client.post(f"{url}/api/participants/{slot.token}/complete")
            await timed(tally.completes, request)
            slot.token = None


async def one_round(
    client: httpx.AsyncClient, target: Target, seconds: float, events: bool
) -> tuple:
    """(trials, seconds, server CPU s, database CPU s, Tally) of `seconds` of load."""
    tally, stop = Tally(), asyncio.Event()
    began, server, db = time.perf_counter(), target.cpu(), target.database_cpu()
    tasks = [
        asyncio.create_task(take_part(client, target, slot, stop, tally, events))
        for slot in target.slots
    ]
    await asyncio.sleep(seconds)
    stop.set()
    await asyncio.gather(*tasks)
    elapsed = time.perf_counter() - began
    return len(tally.trials), elapsed, target.cpu() - server, target.database_cpu() - db, tally


async def measure(targets: list[Target], in_flight: int, args: argparse.Namespace) -> None:
    # Idle connections dropped after 1 s, before uvicorn's 5 s keep-alive timeout closes one
    # under a request: a target's connections idle while the other's round runs.
    limits = httpx.Limits(
        max_connections=in_flight, max_keepalive_connections=in_flight, keepalive_expiry=1.0
    )
    for target in targets:
        target.slots, target.rounds = [Slot() for _ in range(in_flight)], []
    async with AsyncClients(len(targets), limits) as clients:
        for round_ in range(args.rounds + 1):  # the first: warm-up
            order = list(zip(targets, clients, strict=True))
            if round_ % 2:
                order.reverse()
            for target, client in order:
                result = await one_round(client, target, args.round_s, not args.no_events)
                if round_:
                    target.rounds.append(result)
                else:
                    analyze(target.database_url)  # as autovacuum would (`harness.analyze`)


class AsyncClients:
    """One httpx client per server (its connections kept open for the whole run)."""

    def __init__(self, count: int, limits: httpx.Limits) -> None:
        self.clients = [httpx.AsyncClient(limits=limits, timeout=60) for _ in range(count)]

    async def __aenter__(self) -> list[httpx.AsyncClient]:
        return self.clients

    async def __aexit__(self, *_: object) -> None:
        for client in self.clients:
            await client.aclose()


def percentile(values: list[float], q: int) -> float:
    if len(values) < 2:
        return values[0] if values else float("nan")
    return statistics.quantiles(values, n=100, method="inclusive")[q - 1]


def per_round(result: tuple) -> dict:
    trials, elapsed, cpu, db, tally = result
    return {
        "trials_per_s": round(trials / elapsed, 1),
        "server_cpu_ms_per_trial": round(1000 * cpu / max(1, trials), 3),
        "database_cpu_ms_per_trial": round(1000 * db / max(1, trials), 3),
        "trial_p50_ms": round(percentile(tally.trials, 50), 2),
        "trial_p99_ms": round(percentile(tally.trials, 99), 2),
        "start_p50_ms": round(percentile(tally.starts, 50), 2),
        "complete_p50_ms": round(percentile(tally.completes, 50), 2),
        "trials": trials,
        "starts": len(tally.starts),
    }


def summary(target: Target) -> dict:
    rounds = [per_round(result) for result in target.rounds]
    keys = [key for key in rounds[0] if key not in ("trials", "starts")]
    medians = {key: round(statistics.median(r[key] for r in rounds), 3) for key in keys}
    ratios = [r["start_p50_ms"] / r["trial_p50_ms"] for r in rounds]
    medians["start_over_trial_p50"] = round(statistics.median(ratios), 3)
    return {"median": medians, "rounds": rounds}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--database", choices=["postgresql", "sqlite"], default="postgresql")
    parser.add_argument("--in-flight", type=int, nargs="+", default=[10, 50])
    parser.add_argument("--rounds", type=int, default=6)
    parser.add_argument("--round-s", type=float, default=15)
    parser.add_argument(
        "--no-events", action="store_true", help="only the answers: no page, heartbeat or event"
    )
    parser.add_argument("--baseline", type=Path, help="another checkout to serve beside this one")
    parser.add_argument(
        "--baseline-page",
        choices=["separate", "carried"],
        default="separate",
        help="the baseline's page protocol: `separate` (a checkout before the answer carried "
        "the played event: the event alone and a heartbeat after the start) or `carried`",
    )
    parser.add_argument("--profile", type=Path, help="write the server's cProfile stats here")
    args = parser.parse_args()
    report: dict = {"database": args.database, "load_average_before": os.getloadavg()}
    names = ["perceptlab"] + (["baseline"] if args.baseline else [])
    with ExitStack() as stack:
        tmp = Path(stack.enter_context(tempfile.TemporaryDirectory()))
        folder = stack.enter_context(design_folder())
        targets = []
        for name in names:
            (tmp / name).mkdir()
            url = stack.enter_context(fresh_database(args.database, tmp / name))
            server = ServerProcess(
                url,
                folder,
                tmp / f"{name}.log",
                profile=args.profile.resolve() if args.profile and name == "perceptlab" else None,
                checkout=args.baseline.resolve() if name == "baseline" else None,
            )
            server.start()
            stack.callback(server.stop)
            carried = name != "baseline" or args.baseline_page == "carried"
            targets.append(Target(name, server, url, carried=carried))
        for in_flight in args.in_flight:
            asyncio.run(measure(targets, in_flight, args))
            figures = {target.name: summary(target) for target in targets}
            if args.baseline:
                ours, theirs = (figures[n]["rounds"] for n in names)
                figures["cpu_ratio_perceptlab_over_baseline"] = round(
                    statistics.median(
                        a["server_cpu_ms_per_trial"] / b["server_cpu_ms_per_trial"]
                        for a, b in zip(ours, theirs, strict=True)
                    ),
                    3,
                )
            report[f"in_flight_{in_flight}"] = figures
        for target in targets:
            target.server.stop()
            engine = make_engine(target.database_url)
            report[f"{target.name}_acknowledged"] = target.acknowledged
            report[f"{target.name}_stored_in_db"] = stored_count(engine)
            engine.dispose()
    report["load_average_after"] = os.getloadavg()
    print(json.dumps(report, indent=1))
    for in_flight in args.in_flight:
        for name in names:
            m = report[f"in_flight_{in_flight}"][name]["median"]
            print(
                f"{name}, {in_flight} in flight: {m['server_cpu_ms_per_trial']:.2f} ms server CPU "
                f"per stored trial (goal <= 1.75), {m['trials_per_s']:.0f} trials/s, trial p50 "
                f"{m['trial_p50_ms']:.1f} ms, start p50 {m['start_p50_ms']:.1f} ms "
                f"({m['start_over_trial_p50']:.2f} x the trial's; goal <= 3)"
            )
    lost = any(report[f"{n}_acknowledged"] != report[f"{n}_stored_in_db"] for n in names)
    return 1 if lost else 0


if __name__ == "__main__":
    sys.exit(main())
