"""Shared fixtures: databases (SQLite and, when reachable, PostgreSQL), designs with real clips,
an app on a test client, and a live server for the browser tests."""

from __future__ import annotations

import os
import shutil
import socket
import subprocess
import sys
import time
import uuid
from pathlib import Path

import httpx
import pytest
from perceptlab.server.config import Settings
from perceptlab.server.store.migrate import upgrade
from sqlalchemy import create_engine, text

ROOT = Path(__file__).resolve().parent.parent
EXPERIMENTS = ROOT / "experiments"
TESTS = ROOT / "tests"
DESIGNS = TESTS / "designs"
# Test modules share helpers by module name (`from test_api import start`): every folder of
# tests is importable, whichever was collected first.
for _folder in sorted({path.parent for path in TESTS.rglob("test_*.py")}):
    if str(_folder) not in sys.path:
        sys.path.append(str(_folder))
POSTGRES_URL = os.environ.get(
    "PERCEPTLAB_TEST_POSTGRES_URL", "postgresql+psycopg://postgres@127.0.0.1:5432/test"
)


def _postgres_reason() -> str | None:
    try:
        engine = create_engine(POSTGRES_URL, connect_args={"connect_timeout": 3})
        with engine.connect() as connection:
            connection.execute(text("select 1"))
        engine.dispose()
    except Exception as error:  # any failure to connect means: skip, and say why
        return f"PostgreSQL not reachable at {POSTGRES_URL}: {type(error).__name__}: {error}"
    return None


@pytest.fixture(scope="session")
def postgres_server() -> str:
    reason = _postgres_reason()
    if reason:
        pytest.skip(reason)
    return POSTGRES_URL


def _fresh_postgres(server_url: str) -> tuple[str, callable]:
    name = f"perceptlab_test_{uuid.uuid4().hex[:10]}"
    admin = create_engine(server_url, isolation_level="AUTOCOMMIT")
    with admin.connect() as connection:
        connection.execute(text(f'CREATE DATABASE "{name}"'))

    def drop() -> None:
        with admin.connect() as connection:
            connection.execute(text(f'DROP DATABASE IF EXISTS "{name}" WITH (FORCE)'))
        admin.dispose()

    return server_url.rsplit("/", 1)[0] + f"/{name}", drop


@pytest.fixture(params=["sqlite", "postgresql"])
def database_url(request, tmp_path) -> str:
    """A new, migrated database of each kind (tests run after `alembic upgrade head`)."""
    if request.param == "sqlite":
        url = f"sqlite:///{tmp_path / 'test.db'}"
        upgrade(url)
        yield url
        return
    server_url = request.getfixturevalue("postgres_server")
    url, drop = _fresh_postgres(server_url)
    upgrade(url)
    yield url
    drop()


@pytest.fixture
def sqlite_url(tmp_path) -> str:
    url = f"sqlite:///{tmp_path / 'test.db'}"
    upgrade(url)
    return url


def build_design_clips(yaml_path: Path) -> None:
    from perceptlab.server.design.loading import load_design
    from perceptlab.stimuli.pipeline.build import ClipSpec, build_clips

    loaded = load_design(yaml_path, check_files=False)
    design = loaded.design
    specs = [ClipSpec(s.id, s.file, dict(s.levels), dict(s.make)) for s in design.every_stimulus]
    clips = design.clips
    build_clips(
        specs,
        loaded.clip_dir,
        fps=clips.fps,
        width=clips.width,
        height=clips.height,
        progress=False,
    )


@pytest.fixture(scope="session")
def experiments_dir(tmp_path_factory) -> Path:
    """A folder with the demo and the test designs, their clips built (real H.264 files)."""
    root = tmp_path_factory.mktemp("site")
    folder = root / "experiments"
    folder.mkdir()
    for path in [EXPERIMENTS / "demo.yaml", EXPERIMENTS / "demo.csv", *DESIGNS.glob("*")]:
        shutil.copy(path, folder / path.name)
    for design in folder.glob("*.yaml"):
        build_design_clips(design)
    return folder


@pytest.fixture
def settings(database_url, experiments_dir) -> Settings:
    return Settings(database_url=database_url, experiments_dir=experiments_dir)


@pytest.fixture
def client(settings):
    from fastapi.testclient import TestClient
    from perceptlab.server.http.app import create_app

    with TestClient(create_app(settings)) as test_client:
        yield test_client


def free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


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
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline:
            try:
                if httpx.get(self.url + "/", timeout=1).status_code == 200:
                    return
            except httpx.HTTPError:
                time.sleep(0.2)
        raise RuntimeError("the server did not start within 30 s")

    def stop(self) -> None:
        if self.process:
            self.process.terminate()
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


@pytest.fixture
def live_server(sqlite_url, experiments_dir):
    server = LiveServer(sqlite_url, experiments_dir)
    server.start()
    yield server
    server.stop()


@pytest.fixture
def postgres_or_sqlite_server(database_url, experiments_dir):
    """A live server on each kind of database (loopback exempt from the start rate limit)."""
    server = LiveServer(database_url, experiments_dir, PERCEPTLAB_RATE_LIMIT_EXEMPT='["127.0.0.1"]')
    server.start()
    yield server
    server.stop()


# Debian's Chromium, headless, driven by Playwright; never a downloaded browser.
CHROMIUM = Path("/usr/bin/chromium")
FLAGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
    "--autoplay-policy=no-user-gesture-required",
]


@pytest.fixture(scope="module")
def browser():
    if not CHROMIUM.exists():
        pytest.skip(
            "Debian's chromium is not installed at /usr/bin/chromium (apt-get install chromium)"
        )
    from playwright.sync_api import sync_playwright

    with sync_playwright() as playwright:
        launched = playwright.chromium.launch(executable_path=str(CHROMIUM), args=FLAGS)
        yield launched
        launched.close()


@pytest.fixture
def page(browser):
    context = browser.new_context()
    page = context.new_page()
    page.set_default_timeout(20_000)
    errors: list[str] = []
    page.on("pageerror", lambda error: errors.append(str(error)))
    yield page
    context.close()
    assert not errors, f"JavaScript errors: {errors}"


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
