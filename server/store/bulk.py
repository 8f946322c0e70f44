"""Many rows of one table in one go: a session start's trial rows.

On PostgreSQL the rows go by ``COPY ... FROM STDIN`` on the session's own connection, in its
transaction: about a third of the CPU of an executemany of the same INSERT through SQLAlchemy
(0.65 against 1.6-2.3 ms for a session's 48 trials, measured here), which is most of what a
start costs beyond its few lookups. Elsewhere (SQLite, in process) the executemany is cheap.
JSON columns are written as SQLAlchemy writes them (``json.dumps``; None as JSON ``null``, not
SQL NULL), so the rows are the same either way.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from typing import Any

from sqlalchemy import JSON, Table, insert
from sqlalchemy.orm import Session


def insert_rows(session: Session, table: Table, rows: list[dict[str, Any]]) -> None:
    """Insert `rows` (each a dict of the same columns) into `table` within the session's
    transaction."""
    if not rows:
        return
    connection = session.connection()
    if connection.dialect.name != "postgresql":
        session.execute(insert(table), rows)
        return
    names = list(rows[0])
    converters = [_converter(table.c[name].type) for name in names]
    quoted = ", ".join(f'"{name}"' for name in names)
    raw = connection.connection.driver_connection  # psycopg's, in the session's transaction
    assert raw is not None, "a session's connection has its driver's"
    with raw.cursor() as cursor, cursor.copy(f"COPY {table.name} ({quoted}) FROM STDIN") as copy:
        for row in rows:
            copy.write_row(
                [convert(row[name]) for name, convert in zip(names, converters, strict=True)]
            )


def _converter(kind: Any) -> Callable[[Any], Any]:
    if not isinstance(kind, JSON):
        return lambda value: value
    if kind.none_as_null:
        return lambda value: None if value is None else json.dumps(value)
    return json.dumps
