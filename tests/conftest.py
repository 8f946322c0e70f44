"""Shared fixtures: databases (SQLite and, when reachable, PostgreSQL), designs with real clips,
an app on a test client, and a live server for the browser tests.

What the fixtures are made of (paths, servers, databases, clips, the steps of a session) is in
the helpers package, which the test modules import too; nothing imports this file.
"""

from __future__ import annotations

import hashlib
import shutil
import sqlite3
import tempfile
import time
from collections.abc import Iterator
from contextlib import closing
from pathlib import Path

import pytest
from helpers.browser import CHROMIUM, FLAGS
from helpers.clips import build_design_clips
from helpers.paths import DESIGNS, EXPERIMENTS, ROOT, TESTS
from helpers.postgres import POSTGRES_URL, fresh_postgres, postgres_reason
from helpers.servers import LiveServer
from perceptlab.server.config import Settings
from perceptlab.server.store.migrate import upgrade

# The markers (registered in pyproject.toml) that a test gets from what it uses; the ones its
# fixtures cannot tell (a server or a command started in the test itself) its module sets.
BROWSER_FIXTURES = {"browser", "page"}  # Debian's Chromium
SERVER_FIXTURES = {"live_server", "postgres_or_sqlite_server"}  # `perceptlab serve` processes
WEB = TESTS / "web"  # the page in Chromium, every test


@pytest.hookimpl(tryfirst=True)  # before `-m` deselects by these markers
def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    for item in items:
        fixtures = set(getattr(item, "fixturenames", ()))
        if fixtures & BROWSER_FIXTURES or item.path.is_relative_to(WEB):
            item.add_marker(pytest.mark.browser)
        if "postgres_server" in fixtures or _on_postgresql(item):
            item.add_marker(pytest.mark.postgres)
        if fixtures & SERVER_FIXTURES:
            item.add_marker(pytest.mark.slow)


def _on_postgresql(item: pytest.Item) -> bool:
    """Whether a fixture of the test is in its "postgresql" case (database_url's, or any other
    fixture parametrised over the kinds of database)."""
    callspec = getattr(item, "callspec", None)
    if not isinstance(item, pytest.Function) or callspec is None:
        return False
    fixtures = item._fixtureinfo.name2fixturedefs
    params = callspec.params.items()
    return any(
        name in fixtures and isinstance(value, str) and value == "postgresql"
        for name, value in params
    )


@pytest.fixture(scope="session")
def postgres_server() -> str:
    reason = postgres_reason()
    if reason:
        pytest.skip(reason)
    return POSTGRES_URL


@pytest.fixture(scope="session")
def migrated_sqlite(tmp_path_factory) -> Path:
    """One SQLite database after `alembic upgrade head`, which each test gets a copy of: running
    the migrations for every test took about half a second each."""
    path = tmp_path_factory.mktemp("migrated") / "migrated.db"
    upgrade(f"sqlite:///{path}")
    return path


def _sqlite_copy(migrated: Path, folder: Path) -> str:
    """A copy of the migrated database in `folder`, made by SQLite's backup (the database is in
    WAL mode, so its file alone need not hold everything)."""
    target = folder / "test.db"
    with closing(sqlite3.connect(migrated)) as source, closing(sqlite3.connect(target)) as copy:
        source.backup(copy)
    return f"sqlite:///{target}"


@pytest.fixture(params=["sqlite", "postgresql"])
def database_url(request, tmp_path) -> Iterator[str]:
    """A new, migrated database of each kind (tests run after `alembic upgrade head`)."""
    if request.param == "sqlite":
        yield _sqlite_copy(request.getfixturevalue("migrated_sqlite"), tmp_path)
        return
    server_url = request.getfixturevalue("postgres_server")
    url, drop = fresh_postgres(server_url)
    upgrade(url)
    yield url
    drop()


@pytest.fixture
def sqlite_url(migrated_sqlite, tmp_path) -> str:
    return _sqlite_copy(migrated_sqlite, tmp_path)


@pytest.fixture(scope="session")
def experiments_dir(tmp_path_factory, request) -> Path:
    """A folder with the demo and the test designs, their clips built (real H.264 files).

    Building them takes the better part of a minute, so a built copy is kept in pytest's cache
    (.pytest_cache), under a key made of everything the clips are made from: the designs, the
    stimuli package, the design loader and ffmpeg's version. Each session (each xdist worker)
    gets its own copy of it."""
    root = tmp_path_factory.mktemp("site")
    cache = getattr(request.config, "cache", None)  # None under -p no:cacheprovider
    if cache is None:
        _build_site(root)
    else:
        shutil.copytree(_cached_site(cache), root, dirs_exist_ok=True)
    return root / "experiments"


def _build_site(root: Path) -> None:
    folder = root / "experiments"
    folder.mkdir(parents=True)
    for path in [EXPERIMENTS / "demo.yaml", EXPERIMENTS / "demo.csv", *DESIGNS.glob("*")]:
        shutil.copy(path, folder / path.name)
    for design in folder.glob("*.yaml"):
        build_design_clips(design)


def _cached_site(cache: pytest.Cache) -> Path:
    import imageio_ffmpeg

    digest = hashlib.sha256(imageio_ffmpeg.get_ffmpeg_version().encode())
    made_from = [EXPERIMENTS / "demo.yaml", EXPERIMENTS / "demo.csv", *DESIGNS.glob("*")]
    for folder in (ROOT / "stimuli", ROOT / "server" / "design"):
        made_from += [
            path
            for path in folder.rglob("*")
            if path.is_file() and not {"clips", "plots", "__pycache__"} & set(path.parts)
        ]
    for path in sorted(made_from):
        digest.update(path.relative_to(ROOT).as_posix().encode() + b"\0" + path.read_bytes())
    sites = cache.mkdir("experiments-site")
    site = sites / digest.hexdigest()[:20]
    if not site.is_dir():
        # Built beside it and renamed into place: another worker may be building it too.
        building = Path(tempfile.mkdtemp(prefix="building-", dir=sites))
        _build_site(building)
        try:
            building.rename(site)
        except OSError:  # the other one was first: its copy is the same
            shutil.rmtree(building, ignore_errors=True)
        for old in sites.iterdir():  # earlier keys, and builds interrupted long ago
            if old != site and time.time() - old.stat().st_mtime > 3600:
                shutil.rmtree(old, ignore_errors=True)
    return site


@pytest.fixture
def settings(database_url, experiments_dir) -> Settings:
    return Settings(database_url=database_url, experiments_dir=experiments_dir)


@pytest.fixture
def client(settings):
    from fastapi.testclient import TestClient
    from perceptlab.server.http.app import create_app

    with TestClient(create_app(settings)) as test_client:
        yield test_client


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
