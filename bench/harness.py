"""What the benchmarks share: a fresh database, a design with built clips, a server process that
can be SIGKILLed and restarted, and the audit of stored responses against acknowledged ones."""

from __future__ import annotations

import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
import uuid
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import httpx
from sqlalchemy import Engine, create_engine, select, text

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from perceptlab.server.store.models import Participant, Response, Trial  # noqa: E402

LOAD_DESIGN = ROOT / "tests" / "designs" / "load-48.yaml"
POSTGRES = "postgresql+psycopg://postgres@127.0.0.1:5432/test"


@contextmanager
def fresh_database(kind: str, folder: Path, server_url: str = POSTGRES) -> Iterator[str]:
    """A new migrated database: a SQLite file in `folder`, or a new PostgreSQL database."""
    from perceptlab.server.store.migrate import upgrade

    if kind == "sqlite":
        url = f"sqlite:///{folder / 'bench.db'}"
        upgrade(url)
        yield url
        return
    name = f"perceptlab_bench_{uuid.uuid4().hex[:10]}"
    admin = create_engine(server_url, isolation_level="AUTOCOMMIT")
    with admin.connect() as connection:
        connection.execute(text(f'CREATE DATABASE "{name}"'))
    url = server_url.rsplit("/", 1)[0] + f"/{name}"
    try:
        upgrade(url)
        yield url
    finally:
        with admin.connect() as connection:
            connection.execute(text(f'DROP DATABASE IF EXISTS "{name}" WITH (FORCE)'))
        admin.dispose()


@contextmanager
def design_folder(design: Path = LOAD_DESIGN) -> Iterator[Path]:
    """A temporary experiments folder holding `design` with its clips built."""
    from perceptlab.server.design.loading import load_design
    from perceptlab.stimuli.pipeline.build import ClipSpec, build_clips

    with tempfile.TemporaryDirectory(prefix="perceptlab-bench-") as tmp:
        folder = Path(tmp) / "experiments"
        folder.mkdir()
        shutil.copy(design, folder / design.name)
        loaded = load_design(folder / design.name, check_files=False)
        specs = [
            ClipSpec(s.id, s.file, dict(s.levels), dict(s.make)) for s in loaded.design.stimuli
        ]
        build_clips(specs, loaded.clip_dir, progress=False)
        yield folder


def analyze(url: str) -> None:
    """Gather PostgreSQL's table statistics, as its autovacuum does once a table has some rows.

    A machine whose PostgreSQL runs with autovacuum off never gathers them: a statement
    prepared while a table was nearly empty then keeps a plan made for an empty table (a trial
    found by scanning every trial, slower with every session) on that connection for good. The
    benchmarks call this after the warm-up, so every platform is measured as on a default
    PostgreSQL. Nothing on SQLite."""
    if not url.startswith("postgresql"):
        return
    engine = create_engine(url, isolation_level="AUTOCOMMIT")
    with engine.connect() as connection:
        connection.execute(text("ANALYZE"))
    engine.dispose()


def free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


class ServerProcess:
    """`perceptlab serve` in its own process group, so SIGKILL takes every worker with it."""

    def __init__(
        self,
        database_url: str,
        experiments: Path,
        log: Path,
        workers: int = 1,
        profile: Path | None = None,
        checkout: Path | None = None,
    ) -> None:
        self.database_url, self.experiments, self.log = database_url, experiments, log
        self.workers = workers
        # cProfile's statistics written there (bench/profiled.py); the code of another checkout
        # served instead of this one's (bench/checkout.py)
        self.profile, self.checkout = profile, checkout
        self.port = free_port()
        self.url = f"http://127.0.0.1:{self.port}"
        self.process: subprocess.Popen | None = None

    def start(self, timeout_s: float = 60) -> None:
        command = [sys.executable, "-m", "perceptlab"]
        if self.profile is not None:
            command = [sys.executable, str(ROOT / "bench" / "profiled.py"), str(self.profile)]
        elif self.checkout is not None:
            command = [sys.executable, str(ROOT / "bench" / "checkout.py"), str(self.checkout)]
        command += ["serve", "--port", str(self.port)]
        command += ["--experiments", str(self.experiments), "--workers", str(self.workers)]
        env = {
            **os.environ,
            "DATABASE_URL": self.database_url,
            "PERCEPTLAB_EXPERIMENTS_DIR": str(self.experiments),
            "PERCEPTLAB_RATE_LIMIT_EXEMPT": '["127.0.0.1"]',  # every bot comes from loopback
        }
        with self.log.open("ab") as out:
            self.process = subprocess.Popen(
                command,
                env=env,
                cwd=ROOT,
                stdout=out,
                stderr=subprocess.STDOUT,
                start_new_session=True,
            )
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            try:
                if httpx.get(self.url + "/", timeout=1).status_code == 200:
                    return
            except httpx.HTTPError:
                if self.process.poll() is not None:
                    break  # it exited: say why below
                time.sleep(0.1)
        raise RuntimeError(
            f"the server did not start within {timeout_s} s:\n"
            + self.log.read_text(errors="replace")[-3000:]
        )

    def kill(self) -> None:
        os.killpg(self.process.pid, signal.SIGKILL)
        self.process.wait(timeout=10)

    def stop(self) -> None:
        if self.process and self.process.poll() is None:
            os.killpg(self.process.pid, signal.SIGTERM)
            self.process.wait(timeout=15)


def stored_count(engine: Engine) -> int:
    with engine.connect() as connection:
        return connection.scalar(text("select count(*) from responses")) or 0


def audit(engine: Engine, records: list[dict]) -> dict[str, int]:
    """Stored responses against acknowledged ones: lost (missing or different), duplicated."""
    rows: dict[tuple[str, int], list[tuple[float, str]]] = {}
    query = (
        select(Participant.token, Trial.index, Response.value, Response.idempotency_key)
        .join(Trial, Trial.id == Response.trial_id)
        .join(Participant, Participant.id == Trial.participant_id)
    )
    with engine.connect() as connection:
        for token, index, value, key in connection.execute(query):
            rows.setdefault((token, index), []).append((value, key))
        completed = connection.scalar(
            text("select count(*) from participants where completed_at is not null")
        )
    lost = sum(
        1
        for record in records
        if rows.get((record["token"], record["trial_index"]))
        != [(record["value"], record["idempotency_key"])]
    )
    duplicated = sum(len(stored) - 1 for stored in rows.values())
    return {
        "lost": lost,
        "duplicated": duplicated,
        "stored": sum(map(len, rows.values())),
        "completed_in_db": completed,
    }


NGINX = Path("/usr/sbin/nginx")


class Nginx:
    """Debian's nginx running the shipped deploy/nginx.conf in front of local upstreams (as
    tests/server/http/test_multi_instance.py runs it): only the upstreams, the port and the log
    change."""

    def __init__(self, folder: Path, upstream_ports: list[int]) -> None:
        if not NGINX.exists():
            raise RuntimeError("Debian's nginx is not installed at /usr/sbin/nginx")
        self.port = free_port()
        self.url = f"http://127.0.0.1:{self.port}"
        config = (ROOT / "deploy" / "nginx.conf").read_text()
        servers = "\n".join(f"server 127.0.0.1:{port};" for port in upstream_ports)
        config = config.replace("server app:8000;", servers)
        config = config.replace("listen 80;", f"listen 127.0.0.1:{self.port};")
        config = config.replace("/dev/stdout", str(folder / "access.log"))
        (folder / "nginx.conf").write_text(config)
        settings = f"daemon off; pid {folder}/nginx.pid; error_log {folder}/error.log;"
        self.process = subprocess.Popen(
            [NGINX, "-p", str(folder), "-c", str(folder / "nginx.conf"), "-g", settings],
            start_new_session=True,
        )
        deadline = time.monotonic() + 20
        while time.monotonic() < deadline:
            try:
                httpx.get(self.url + "/", timeout=1)
                return
            except httpx.HTTPError:
                if self.process.poll() is not None:
                    break
                time.sleep(0.1)
        raise RuntimeError("nginx did not start: " + (folder / "error.log").read_text())

    def stop(self) -> None:
        os.killpg(self.process.pid, signal.SIGTERM)
        self.process.wait(timeout=10)


def _process_cpu(stat: str) -> float:
    fields = stat.rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def cpu_of(match) -> float:
    """CPU seconds (user + system) so far of the live processes for which `match(pid, pgrp,
    cmdline)` is true."""
    total = 0.0
    for proc in Path("/proc").iterdir():
        if not proc.name.isdigit():
            continue
        try:
            stat = (proc / "stat").read_text()
            pgrp = int(stat.rsplit(")", 1)[1].split()[2])
            if match(int(proc.name), pgrp, (proc / "cmdline").read_bytes()):
                total += _process_cpu(stat)
        except (OSError, ValueError, IndexError):  # gone meanwhile
            continue
    return total


def machine_cpu() -> tuple[float, float]:
    """(busy, total) CPU seconds of the whole machine so far, all cores, from /proc/stat."""
    ticks = [int(x) for x in Path("/proc/stat").read_text().split("\n", 1)[0].split()[1:]]
    idle = ticks[3] + ticks[4]  # idle, iowait
    total = sum(ticks[:8])
    hz = os.sysconf("SC_CLK_TCK")
    return (total - idle) / hz, total / hz
