"""The PostgreSQL server of the tests (PERCEPTLAB_TEST_POSTGRES_URL) and a fresh database on it
for each test that asks."""

from __future__ import annotations

import os
import uuid
from collections.abc import Callable

from sqlalchemy import create_engine, text

POSTGRES_URL = os.environ.get(
    "PERCEPTLAB_TEST_POSTGRES_URL", "postgresql+psycopg://postgres@127.0.0.1:5432/test"
)


def postgres_reason() -> str | None:
    """Why the tests cannot use PostgreSQL, or None when they can."""
    try:
        engine = create_engine(POSTGRES_URL, connect_args={"connect_timeout": 3})
        with engine.connect() as connection:
            connection.execute(text("select 1"))
        engine.dispose()
    except Exception as error:  # any failure to connect means: skip, and say why
        return f"PostgreSQL not reachable at {POSTGRES_URL}: {type(error).__name__}: {error}"
    return None


def fresh_postgres(server_url: str) -> tuple[str, Callable[[], None]]:
    """A new, empty database on the server, and the function that drops it.

    Its name carries the pytest-xdist worker ("gw0", "gw1", ...; "main" without xdist) as well
    as a random part, so tests running at once on different workers never share a database."""
    worker = os.environ.get("PYTEST_XDIST_WORKER", "main")
    name = f"perceptlab_test_{worker}_{uuid.uuid4().hex[:12]}"
    admin = create_engine(server_url, isolation_level="AUTOCOMMIT")
    with admin.connect() as connection:
        connection.execute(text(f'CREATE DATABASE "{name}"'))

    def drop() -> None:
        with admin.connect() as connection:
            connection.execute(text(f'DROP DATABASE IF EXISTS "{name}" WITH (FORCE)'))
        admin.dispose()

    return server_url.rsplit("/", 1)[0] + f"/{name}", drop
