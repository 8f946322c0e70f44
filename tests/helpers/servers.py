"""Servers the tests start as separate processes: `perceptlab serve` as a user starts it (with
its output in a file, when a test reads its errors) and Debian's nginx with the shipped
configuration; and the free port each listens on. `bots_server`: `perceptlab serve` set up for
simulated participants (planning/bots.py)."""

from __future__ import annotations

import itertools
import os
import random
import shutil
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import httpx
import pytest

from helpers.paths import ROOT

# Under pytest-xdist each worker takes its ports from a block of its own below Linux's
# ephemeral range (32768-60999), so two workers never pick the same port in the moment between
# the probe and the server's bind, and no outgoing connection holds one either.
_FIRST_PORT, _PORTS_PER_WORKER = 20_000, 400
_WORKER = os.environ.get("PYTEST_XDIST_WORKER", "")
# A start is waited for, not timed: on a loaded machine a server's first page can take seconds.
START_S, PROBE_S = 90, 5
_CANDIDATES: Iterator[int] | None = None
if _WORKER.startswith("gw") and _WORKER[2:].isdigit():
    _block = _FIRST_PORT + int(_WORKER[2:]) % 30 * _PORTS_PER_WORKER
    _start = random.randrange(_PORTS_PER_WORKER)  # not the same ports as the last run
    _CANDIDATES = (_block + (_start + step) % _PORTS_PER_WORKER for step in itertools.count())


def free_port() -> int:
    """A port nothing listens on now: the kernel's choice, or the next of this xdist worker's."""
    if _CANDIDATES is None:
        with socket.socket() as probe:
            probe.bind(("127.0.0.1", 0))
            return probe.getsockname()[1]
    for _ in range(_PORTS_PER_WORKER):
        port = next(_CANDIDATES)
        with socket.socket() as probe:
            try:
                probe.bind(("127.0.0.1", port))
            except OSError:
                continue  # taken (by anything on the machine): the next one
            return port
    raise RuntimeError(f"no free port among worker {_WORKER}'s {_PORTS_PER_WORKER}")


class LiveServer:
    """`perceptlab serve` in a subprocess, as a user starts it."""

    def __init__(self, database_url: str, experiments: Path, **env: str) -> None:
        self.database_url, self.experiments, self.extra_env = database_url, experiments, env
        self.port = free_port()
        self.url = f"http://127.0.0.1:{self.port}"
        self.process: subprocess.Popen | None = None

    @property
    def env(self) -> dict[str, str]:
        return {**os.environ, "DATABASE_URL": self.database_url, **self.extra_env}

    def start(self) -> None:
        command = [
            sys.executable,
            "-m",
            "perceptlab",
            "serve",
            "--port",
            str(self.port),
            "--experiments",
            str(self.experiments),
        ]
        self.process = subprocess.Popen(command, env=self.env, cwd=ROOT)
        if not self._came_up(START_S):
            self.stop()
            raise RuntimeError(f"the server did not start within {START_S} s")

    def _came_up(self, seconds: float) -> bool:
        """Whether the index page answered 200 within `seconds`; False as soon as the process
        exits. A loaded machine's first page can take seconds: each probe waits for it
        (PROBE_S) rather than giving up and asking again."""
        assert self.process is not None
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline:
            try:
                if httpx.get(self.url + "/", timeout=PROBE_S).status_code == 200:
                    return True
            except httpx.HTTPError:
                if self.process.poll() is not None:
                    return False
                time.sleep(0.1)
        return False

    def stop(self) -> None:
        if self.process:
            self.process.terminate()
            try:
                self.process.wait(timeout=10)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait(timeout=10)

    def cli(self, *args: str) -> subprocess.CompletedProcess:
        return subprocess.run(
            [sys.executable, "-m", "perceptlab", *args],
            env=self.env,
            cwd=ROOT,
            capture_output=True,
            text=True,
            check=False,
        )


@contextmanager
def bots_server(database_url: str, experiments: Path, **env: str) -> Iterator[LiveServer]:
    """`perceptlab serve` for simulated participants, started and, on leaving, stopped. Two
    processes render an adaptive design's clips as the bots ask for them, and the per-address
    limit on session starts is off for 127.0.0.1, where every bot starts from (it would
    throttle the run, not protect it). `env`: more settings, or these replaced."""
    bots = {"PERCEPTLAB_RENDER_WORKERS": "2", "PERCEPTLAB_RATE_LIMIT_EXEMPT": '["127.0.0.1"]'}
    server = LiveServer(database_url, experiments, **{**bots, **env})
    server.start()
    try:
        yield server
    finally:
        server.stop()


class LoggedServer(LiveServer):
    """`perceptlab serve` with its output kept in a file, so the test can read its errors."""

    def __init__(
        self, database_url: str, experiments: Path, log: Path, *args: str, **env: str
    ) -> None:
        super().__init__(database_url, experiments, **env)
        self.log, self.args = log, args  # args: more `perceptlab serve` arguments

    @property
    def env(self) -> dict[str, str]:
        # Every bot starts from 127.0.0.1: the per-address limit on session starts would
        # throttle the run, not protect it (a test of that limit passes its own, "[]").
        exempt = {"PERCEPTLAB_RATE_LIMIT_EXEMPT": '["127.0.0.1"]'}
        return {**super().env, **exempt, **self.extra_env}

    def start(self) -> None:
        command = [sys.executable, "-m", "perceptlab", "serve", "--port", str(self.port)]
        command += ["--experiments", str(self.experiments), *self.args]
        with self.log.open("ab") as out:
            self.process = subprocess.Popen(
                command, env=self.env, cwd=ROOT, stdout=out, stderr=subprocess.STDOUT
            )
        if self._came_up(2 * START_S):  # several workers start one after another
            return
        self.stop()
        raise RuntimeError(
            f"the server did not start within {2 * START_S} s:\n"
            + self.log.read_text(errors="replace")[-3000:]
        )

    def stop(self) -> str:  # type: ignore[override]  # and says what it wrote
        """Stop it (killed if it does not stop in 20 s); everything it wrote."""
        if self.process:
            self.process.terminate()
            try:
                self.process.wait(timeout=20)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait(timeout=10)
        return self.log.read_text(errors="replace")

    def kill(self) -> None:
        self.process.kill()  # SIGKILL: no shutdown, no flush, connections cut mid-request
        self.process.wait(timeout=10)


NGINX = Path(shutil.which("nginx") or "/usr/sbin/nginx")


class Nginx:
    """Debian's nginx running the shipped deploy/nginx.conf in front of local upstreams."""

    def __init__(self, folder: Path, upstream_ports: list[int]) -> None:
        if not NGINX.exists():
            pytest.skip(
                "Debian's nginx is not installed at /usr/sbin/nginx (apt-get install nginx)"
            )
        self.port = free_port()
        self.url = f"http://127.0.0.1:{self.port}"
        self.access_log = folder / "access.log"
        config = (ROOT / "deploy" / "nginx.conf").read_text()
        assert "server app:8000;" in config and "listen 80;" in config
        servers = "\n".join(f"server 127.0.0.1:{port};" for port in upstream_ports)
        config = config.replace("server app:8000;", servers)
        config = config.replace("listen 80;", f"listen 127.0.0.1:{self.port};")
        config = config.replace("/dev/stdout", str(self.access_log))
        (folder / "nginx.conf").write_text(config)
        settings = f"daemon off; pid {folder}/nginx.pid; error_log {folder}/error.log;"
        self.process = subprocess.Popen(
            [NGINX, "-p", str(folder), "-c", str(folder / "nginx.conf"), "-g", settings]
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
        self.process.terminate()
        self.process.wait(timeout=10)
