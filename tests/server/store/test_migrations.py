"""The migrations create exactly the tables the models declare, on SQLite and PostgreSQL."""

from __future__ import annotations

from alembic.autogenerate import compare_metadata
from alembic.runtime.migration import MigrationContext
from perceptlab.server.store.db import make_engine
from perceptlab.server.store.migrate import is_current
from perceptlab.server.store.models import Base
from sqlalchemy import inspect


def test_upgrade_head_matches_the_models(database_url):
    engine = make_engine(database_url)
    assert is_current(engine)
    with engine.connect() as connection:
        differences = compare_metadata(MigrationContext.configure(connection), Base.metadata)
    assert differences == []
    tables = set(inspect(engine).get_table_names())
    assert {
        "experiments",
        "experiment_versions",
        "participants",
        "trials",
        "responses",
        "events",
    } <= tables
    engine.dispose()


def test_sqlite_runs_in_wal_mode(sqlite_url):
    engine = make_engine(sqlite_url)
    with engine.connect() as connection:
        assert connection.exec_driver_sql("PRAGMA journal_mode").scalar() == "wal"
    engine.dispose()
