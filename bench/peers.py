"""Benchmark: perceptlab against psiTurk 3.3.1 and oTree 6, one server process each on the same
PostgreSQL, driven by the same client; prints trials stored per second, the ratios
perceptlab/psiTurk and perceptlab/oTree (medians of the rounds), server and PostgreSQL CPU per
stored trial, the start's p50 and a trial's p50/p99, and every round's figures.

    .venv/bin/python bench/peers.py [--rounds 5] [--seconds 30] [--concurrency 10,50]
                                    [--only perceptlab,psiturk,otree] [--json FILE]

psiTurk and oTree are installed from the package registry into virtual environments of their
own outside the repository (~/.cache/perceptlab-peers/, made on the first run and reused), and
run from copies of the small projects in bench/peers/ (a psiTurk project, an oTree app of 48
rounds with one IntegerField). Each platform gets a new database on PostgreSQL at
127.0.0.1:5432 (dropped at the end) and one server process on loopback: perceptlab's uvicorn
with one worker, psiTurk's gunicorn with one (gevent) worker, `otree prodserver` (one uvicorn
process, plus the timeout worker it starts beside it, counted with it).

The client is one asyncio client in this process (bench/peers/wire.py, a lean HTTP/1.1 client;
`--client httpx` for httpx's): C participants in flight per platform,
each doing its platform's real participant protocol (bench/peers/protocols.py) from its start
through 48 trials with no think time, a new participant taking the place of each one that
finishes. The platforms take turns in rounds of `--seconds` (the order rotating), so each sees
the same background load; between its rounds a platform's participants wait where they are and
go on in its next round (a round is a stretch of a running study, not C simultaneous starts).
A warm-up of a few seconds each goes first and is not counted. CPU is read
from /proc: the server's process group, and PostgreSQL's backends serving its database.
Afterwards every trial is counted in each database: the run fails unless each acknowledged
trial is stored exactly once.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
import uuid
from pathlib import Path

import httpx

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parent / "peers"))

from harness import ServerProcess, analyze, cpu_of, design_folder, free_port  # noqa: E402
from protocols import USER_AGENT, Gate, Tally, otree, perceptlab, psiturk  # noqa: E402
from sqlalchemy import create_engine, text  # noqa: E402
from tables import report  # noqa: E402
from wire import Client, Pool  # noqa: E402

PLATFORMS = ("perceptlab", "psiturk", "otree")
HERE = Path(__file__).resolve().parent / "peers"
VENVS = Path.home() / ".cache" / "perceptlab-peers"
PACKAGES = {
    # psiTurk 3.3.1 imports an API that cryptography 39 removed.
    "psiturk": ["psiturk==3.3.1", "cryptography<39", "psycopg2-binary"],
    "otree": ["otree>=6,<7", "psycopg2-binary"],
}
ADMIN = "postgresql+psycopg://postgres@127.0.0.1:5432/test"
WARMUP_S = 5.0


def python_for(platform: str) -> str:
    """psiTurk 3.3.1's pins (Flask 1, gevent) want an older Python than the project's."""
    if platform == "psiturk":
        for name in ("python3.10", "python3.9"):
            found = shutil.which(name)
            if found and subprocess.run([found, "-V"], capture_output=True).returncode == 0:
                return found
        for found in sorted(Path.home().glob(".pyenv/versions/3.10*/bin/python")):
            return str(found)
    return sys.executable


def venv(platform: str) -> Path:
    """The platform's virtual environment, made (or its packages installed) if need be."""
    folder = VENVS / platform
    marker = folder / "perceptlab-peers.txt"
    wanted = "\n".join(PACKAGES[platform])
    if marker.exists() and marker.read_text() == wanted:
        return folder
    print(f"installing {' '.join(PACKAGES[platform])} in {folder}", file=sys.stderr)
    if not (folder / "bin" / "python").exists():
        subprocess.run([python_for(platform), "-m", "venv", str(folder)], check=True)
    pip = [str(folder / "bin" / "python"), "-m", "pip", "install", "-q"]
    subprocess.run(pip + PACKAGES[platform], check=True)
    marker.write_text(wanted)
    return folder


class Peer:
    """One platform's server process on its own database."""

    def __init__(self, platform: str, tmp: Path, suffix: str) -> None:
        self.platform = platform
        self.database = f"peers_{platform}_{suffix}"
        self.sqlalchemy_url = f"postgresql+psycopg://postgres@127.0.0.1:5432/{self.database}"
        self.tmp = tmp / platform
        self.tmp.mkdir()
        self.log = self.tmp / "server.log"
        self.process: subprocess.Popen | None = None
        self.server: ServerProcess | None = None
        self.join_codes: list[str] = []
        self.sockets = True  # oTree's pages open their websocket
        self.events = True  # perceptlab's page sends a `played` event per trial, with the answer

    def create_database(self) -> None:
        with create_engine(ADMIN, isolation_level="AUTOCOMMIT").connect() as connection:
            connection.execute(text(f'CREATE DATABASE "{self.database}"'))

    def drop_database(self) -> None:
        engine = create_engine(ADMIN, isolation_level="AUTOCOMMIT")
        with engine.connect() as connection:
            connection.execute(text(f'DROP DATABASE IF EXISTS "{self.database}" WITH (FORCE)'))
        engine.dispose()

    def start(self, experiments: Path) -> None:
        if self.platform == "perceptlab":
            from perceptlab.server.store.migrate import upgrade

            upgrade(self.sqlalchemy_url)
            self.server = ServerProcess(self.sqlalchemy_url, experiments, self.log, workers=1)
            self.server.start()
            self.process, self.url = self.server.process, self.server.url
            return
        port = free_port()
        self.url = f"http://127.0.0.1:{port}"
        folder = self.tmp / "project"
        shutil.copytree(HERE / self.platform, folder)
        bin_ = venv(self.platform) / "bin"
        env = {**os.environ, "PATH": f"{bin_}:{os.environ['PATH']}"}
        if self.platform == "psiturk":
            # psiTurk reads DATABASE_URL and PORT from the environment over its config.txt.
            env |= {"DATABASE_URL": self.libpq_url("postgres"), "PORT": str(port)}
            launch = "from psiturk.experiment_server import launch; launch()"
            command = [str(bin_ / "python"), "-c", launch]
            probe = "/ad?hitId=probe&assignmentId=probe&mode=live"
        else:
            env |= {"DATABASE_URL": self.libpq_url("postgresql"), "OTREE_PRODUCTION": "1"}
            command = [str(bin_ / "otree"), "prodserver", f"127.0.0.1:{port}"]
            probe = "/favicon.ico"
        self.env, self.folder = env, folder
        with self.log.open("ab") as out:
            self.process = subprocess.Popen(
                command, env=env, cwd=folder, stdout=out, stderr=subprocess.STDOUT,
                start_new_session=True,  # its own process group: its CPU, and stopping it
            )  # fmt: skip
        deadline = time.monotonic() + 90
        while time.monotonic() < deadline:
            try:
                httpx.get(self.url + probe, timeout=2, headers={"User-Agent": USER_AGENT})
                return
            except httpx.HTTPError:
                if self.process.poll() is not None:
                    break
                time.sleep(0.2)
        raise RuntimeError(f"{self.platform} did not start:\n{self.log.read_text()[-3000:]}")

    def libpq_url(self, scheme: str) -> str:
        return f"{scheme}://postgres@127.0.0.1:5432/{self.database}"

    def new_otree_session(self, participants: int) -> str:
        """New oTree participants, `participants` of them, made as its `create_session` command
        makes them (every round's rows up front); the code of the join link they share."""
        subprocess.run(
            [str(venv("otree") / "bin" / "otree"), "create_session", "ratings", str(participants)],
            env=self.env, cwd=self.folder, check=True, capture_output=True,
        )  # fmt: skip
        engine = create_engine(self.sqlalchemy_url)
        with engine.connect() as connection:
            code = connection.scalar(
                text("select _anonymous_code from otree_session order by id desc limit 1")
            )
        engine.dispose()
        return code

    def server_cpu(self) -> float:
        group = self.process.pid
        return cpu_of(lambda _pid, pgrp, _cmd: pgrp == group)

    def database_cpu(self) -> float:
        name = f" {self.database} ".encode()  # a backend's title: "postgres: ... user DB host"
        return cpu_of(lambda _pid, _pgrp, cmd: name in cmd.replace(b"\0", b" ") + b" ")

    def stop(self) -> None:
        if self.server is not None:
            self.server.stop()
        elif self.process is not None and self.process.poll() is None:
            os.killpg(self.process.pid, 15)
            try:
                self.process.wait(timeout=15)
            except subprocess.TimeoutExpired:
                os.killpg(self.process.pid, 9)
                self.process.wait(timeout=10)

    def count(self) -> dict[str, int]:
        """Trials stored in the database, and any stored more than once."""
        engine = create_engine(self.sqlalchemy_url)
        with engine.connect() as connection:
            if self.platform == "perceptlab":
                stored = connection.scalar(text("select count(*) from responses"))
                distinct = connection.scalar(text("select count(distinct trial_id) from responses"))
            elif self.platform == "psiturk":
                stored = distinct = 0
                for (datastring,) in connection.execute(text("select datastring from assignments")):
                    trials = [row for row in json.loads(datastring or "{}").get("data", [])
                              if row["trialdata"].get("phase") == "TEST"]  # fmt: skip
                    stored += len(trials)
                    distinct += len({row["trialdata"]["trial_index"] for row in trials})
            else:
                stored = connection.scalar(
                    text("select count(*) from ratings_player where rating is not null")
                )
                distinct = stored  # one row per participant and round
        engine.dispose()
        return {"stored": stored, "duplicated": stored - distinct}


async def participants(
    peer: Peer, gate: Gate, transport: httpx.AsyncHTTPTransport | Pool, errors: list[str]
) -> None:
    """One place in flight: a participant after another, each through its platform's protocol,
    until cancelled or an error (which fails the run)."""
    while not errors:
        # A participant's own client (its cookies: oTree's join link remembers a browser), over
        # the connections all of them share.
        client: httpx.AsyncClient | Client
        if isinstance(transport, Pool):
            client = Client(transport, peer.url, headers={"user-agent": USER_AGENT})
        else:
            client = httpx.AsyncClient(
                transport=transport,
                base_url=peer.url,
                timeout=120,
                headers={"User-Agent": USER_AGENT},
            )
        try:
            if peer.platform == "otree":
                await otree(client, gate, lambda: peer.join_codes[-1], socket=peer.sockets)
            elif peer.platform == "perceptlab":
                await perceptlab(client, gate, events=peer.events)
            else:
                await psiturk(client, gate)
        except asyncio.CancelledError:
            raise
        except Exception as error:  # noqa: BLE001 - reported, and the run fails
            errors.append(f"{type(error).__name__}: {error}")


async def run_round(peer: Peer, gate: Gate, seconds: float, errors: list[str]) -> dict:
    """Open the platform's gate for `seconds`, then wait for the steps in flight: its figures."""
    tally = gate.tally = Tally()
    cpu, db, client_cpu = peer.server_cpu(), peer.database_cpu(), time.process_time()
    started = time.perf_counter()
    gate.open.set()
    await asyncio.sleep(seconds)
    gate.open.clear()
    await gate.idle.wait()
    elapsed = time.perf_counter() - started
    return {
        "elapsed_s": elapsed,
        "trials": tally.stored,
        "participants": tally.participants,
        "completed": tally.completed,
        "starts_ms": tally.starts_ms,
        "trials_ms": tally.trials_ms,
        "server_cpu_s": peer.server_cpu() - cpu,
        "database_cpu_s": peer.database_cpu() - db,
        "client_cpu_s": time.process_time() - client_cpu,
        "load_average": os.getloadavg()[0],
        "errors": errors[:5],
    }


def otree_participants(concurrency: int, seconds: float, rate: float) -> int:
    """Enough new participants for one round at `rate` trials/s."""
    return concurrency + int(1.5 * rate * seconds / 48) + 10


async def measure(peers: dict[str, Peer], args: argparse.Namespace) -> dict:
    """For each concurrency: C places in flight per platform, the platforms taking turns."""
    results: dict = {}
    for concurrency in args.concurrency:
        # Idle connections are dropped after 1 s, before any server's keep-alive timeout
        # (gunicorn's 2 s, uvicorn's 5 s) can close one under a request: between its rounds a
        # platform's connections idle, and a request sent on one the server is closing fails
        # (a browser would resend it; this client counts it as an error).
        limits = httpx.Limits(
            max_connections=concurrency, max_keepalive_connections=concurrency, keepalive_expiry=1.0
        )
        transports: dict[str, httpx.AsyncHTTPTransport | Pool] = {
            name: Pool("127.0.0.1", int(peer.url.rsplit(":", 1)[1]), concurrency)
            if args.client == "wire"
            else httpx.AsyncHTTPTransport(limits=limits)
            for name, peer in peers.items()
        }
        gates = {name: Gate() for name in peers}
        errors: dict[str, list[str]] = {name: [] for name in peers}
        tasks = [
            asyncio.create_task(participants(peer, gates[name], transports[name], errors[name]))
            for name, peer in peers.items()
            for _ in range(concurrency)
        ]
        rates = {"otree": 60.0}
        names = list(peers)
        for round_ in range(-1, args.rounds):  # -1: the warm-up
            order = names[round_ % len(names) :] + names[: round_ % len(names)]
            for name in order:
                seconds = WARMUP_S if round_ < 0 else args.seconds
                if name == "otree":  # its participants exist before they arrive
                    wanted = otree_participants(concurrency, seconds, rates["otree"])
                    peers[name].join_codes.append(peers[name].new_otree_session(wanted))
                figures = await run_round(peers[name], gates[name], seconds, errors[name])
                figures["order"] = order.index(name)
                rates[name] = figures["trials"] / figures["elapsed_s"]
                print(
                    f"C={concurrency} round {round_ + 1 if round_ >= 0 else 'warm-up'} {name}: "
                    f"{rates[name]:.1f} trials/s, load {figures['load_average']:.1f}"
                    + (f", ERRORS {figures['errors']}" if figures["errors"] else ""),
                    file=sys.stderr,
                )
                if round_ < 0:
                    analyze(peers[name].sqlalchemy_url)  # as autovacuum would (`harness.analyze`)
                key = (name, concurrency)
                results.setdefault(key, {"rounds": [], "warmup": []})
                results[key]["warmup" if round_ < 0 else "rounds"].append(figures)
        for task in tasks:
            task.cancel()
        await asyncio.gather(*tasks, return_exceptions=True)
        for transport in transports.values():
            await transport.aclose()
    return results


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=5, help="rounds per platform")
    parser.add_argument("--seconds", type=float, default=30, help="length of a round")
    parser.add_argument("--concurrency", default="10,50", help="participants in flight")
    parser.add_argument("--only", default=",".join(PLATFORMS), help="platforms to run")
    parser.add_argument("--json", type=Path, help="write every figure to this file too")
    parser.add_argument(
        "--client",
        choices=("wire", "httpx"),
        default="wire",
        help="the participants' HTTP client: bench/peers/wire.py (default), or httpx's (several "
        "times the client CPU per request, taken from the servers' two cores)",
    )
    parser.add_argument(
        "--otree-without-socket",
        action="store_true",
        help="leave out the websocket each oTree page opens while it is shown",
    )
    parser.add_argument(
        "--perceptlab-without-events",
        action="store_true",
        help="leave out the `played` event perceptlab's page sends with each answer",
    )
    args = parser.parse_args()
    args.concurrency = [int(c) for c in args.concurrency.split(",")]
    only = [name for name in args.only.split(",") if name]
    if unknown := set(only) - set(PLATFORMS):
        parser.error(f"unknown platform(s): {', '.join(sorted(unknown))}")
    for name in only:
        if name != "perceptlab":
            venv(name)
    suffix = uuid.uuid4().hex[:8]
    with tempfile.TemporaryDirectory(prefix="perceptlab-peers-") as tmp, design_folder() as folder:
        peers = {name: Peer(name, Path(tmp), suffix) for name in PLATFORMS if name in only}
        for peer in peers.values():
            peer.sockets = not args.otree_without_socket
            peer.events = not args.perceptlab_without_events
        try:
            for peer in peers.values():
                peer.create_database()
                peer.start(folder)
            results = asyncio.run(measure(peers, args))
            for peer in peers.values():
                peer.stop()
            counts = {name: peer.count() for name, peer in peers.items()}
        finally:
            for peer in peers.values():
                peer.stop()
                peer.drop_database()
    ok, text_, data = report(results, counts, args)
    print(text_)
    if args.json:
        args.json.write_text(json.dumps(data, indent=1))
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
