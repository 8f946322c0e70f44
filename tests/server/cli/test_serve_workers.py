"""`perceptlab serve --workers N`: a worker that answers uvicorn's health check late (as on a
loaded machine) keeps serving; `--timeout-worker-healthcheck` is the wait uvicorn applies.

A worker is made late for real: it is stopped (SIGSTOP) for a while and continued, so its
answering thread cannot reply, as when it waits for the CPU."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import httpx
import pytest
from helpers.paths import ROOT
from helpers.servers import free_port

pytestmark = pytest.mark.slow  # `perceptlab serve` with two workers in a subprocess

# Longer than uvicorn's own 5 s health-check timeout, well inside the one `serve` sets.
LATE_S = 9


def _serve(database_url: str, experiments: Path, log: Path, *args: str) -> tuple:
    port = free_port()
    environment = {k: v for k, v in os.environ.items() if not k.startswith("PERCEPTLAB")}
    environment["DATABASE_URL"] = database_url
    command = [sys.executable, "-m", "perceptlab", "serve", "--port", str(port), "--workers", "2"]
    command += ["--experiments", str(experiments), *args]
    with log.open("ab") as out:
        process = subprocess.Popen(
            command, env=environment, cwd=ROOT, stdout=out, stderr=subprocess.STDOUT
        )
    url = f"http://127.0.0.1:{port}"
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        if len(_workers(process.pid)) == 2:
            try:
                if httpx.get(url + "/", timeout=1).status_code == 200:
                    return process, url
            except httpx.HTTPError:
                pass
        if process.poll() is not None:
            break
        time.sleep(0.2)
    process.kill()
    raise RuntimeError("the server did not start:\n" + log.read_text(errors="replace")[-3000:])


def _workers(parent: int) -> set[int]:
    """The worker processes of uvicorn's supervisor: its children that serve the app (not
    multiprocessing's resource tracker)."""
    found = set()
    for task in Path(f"/proc/{parent}/task").iterdir():
        for child in (task / "children").read_text().split():
            command = Path(f"/proc/{child}/cmdline").read_bytes()
            if b"resource_tracker" not in command:
                found.add(int(child))
    return found


def _stop(process: subprocess.Popen, log: Path) -> str:
    process.terminate()
    try:
        process.wait(timeout=20)
    except subprocess.TimeoutExpired:
        process.kill()
        process.wait(timeout=10)
    return log.read_text(errors="replace")


def _late(worker: int, seconds: float) -> None:
    os.kill(worker, signal.SIGSTOP)
    try:
        time.sleep(seconds)
    finally:
        try:
            os.kill(worker, signal.SIGCONT)
        except ProcessLookupError:  # the supervisor killed it meanwhile
            pass


def test_a_worker_that_answers_the_health_check_late_is_not_killed(
    sqlite_url, experiments_dir, tmp_path
):
    log = tmp_path / "serve.log"
    process, url = _serve(sqlite_url, experiments_dir, log)
    try:
        before = _workers(process.pid)
        _late(min(before), LATE_S)
        time.sleep(1)  # the supervisor's next round of checks
        after = _workers(process.pid)
        replies = [httpx.get(url + "/", timeout=10).status_code for _ in range(6)]
    finally:
        text = _stop(process, log)
    assert after == before, text[-3000:]
    assert "died" not in text, text[-3000:]
    assert replies == [200] * 6


def test_the_timeout_option_is_the_wait_uvicorn_applies(sqlite_url, experiments_dir, tmp_path):
    log = tmp_path / "serve.log"
    process, _url = _serve(sqlite_url, experiments_dir, log, "--timeout-worker-healthcheck", "2")
    try:
        before = _workers(process.pid)
        late = min(before)
        _late(late, 5)  # past the 2 s given
        deadline = time.monotonic() + 20
        while time.monotonic() < deadline and late in _workers(process.pid):
            time.sleep(0.2)
        after = _workers(process.pid)
    finally:
        text = _stop(process, log)
    assert late not in after, text[-3000:]  # killed for answering late, and replaced
    assert f"Child process [{late}] died" in text, text[-3000:]
