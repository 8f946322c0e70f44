"""No command shows the database's password: `perceptlab db upgrade` (run at every start of the
Docker image) and `serve`'s refusal of an old database name the URL as user:***@host."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest
from helpers.paths import ROOT
from helpers.postgres import fresh_postgres
from perceptlab.server.cli.common import shown_url
from sqlalchemy.engine import make_url

PASSWORD = "secretpw"


@pytest.mark.parametrize(
    ("url", "shown"),
    [
        (
            "postgresql+psycopg://postgres:secretpw@127.0.0.1:5432/test",
            "postgresql+psycopg://postgres:***@127.0.0.1:5432/test",
        ),
        ("postgresql://user:secretpw@host/db", "postgresql://user:***@host/db"),
        ("postgresql://user@host/db?password=secretpw", "postgresql://user@host/db?password=***"),
        ("postgresql://user:secret@pw@host:port/db", "postgresql://user:***@host:port/db"),
        ("postgresql://host/db", "postgresql://host/db"),
        ("sqlite:///perceptlab.db", "sqlite:///perceptlab.db"),
        ("sqlite:////tmp/a b/x.db", "sqlite:////tmp/a b/x.db"),
    ],
)
def test_a_shown_url_hides_its_password(url, shown):
    assert shown_url(url) == shown


def perceptlab(*args: str, database_url: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "perceptlab", *args],
        cwd=ROOT,
        env={**os.environ, "DATABASE_URL": database_url},
        capture_output=True,
        text=True,
        check=False,
        timeout=300,
    )


@pytest.fixture
def url_with_password(postgres_server):
    """A new PostgreSQL database, its URL with a password (the test server trusts any)."""
    url, drop = fresh_postgres(postgres_server)
    yield make_url(url).set(password=PASSWORD).render_as_string(hide_password=False)
    drop()


def test_db_upgrade_and_serve_never_print_the_password(url_with_password):
    assert PASSWORD in url_with_password
    serve = perceptlab("serve", "--port", "1", database_url=url_with_password)
    assert serve.returncode == 1 and "run 'perceptlab db upgrade' first" in serve.stderr
    upgrade = perceptlab("db", "upgrade", database_url=url_with_password)
    assert upgrade.returncode == 0, upgrade.stderr
    assert "postgres:***@127.0.0.1" in upgrade.stdout
    for done in (serve, upgrade):
        assert PASSWORD not in done.stdout + done.stderr
