"""The engine's pool on PostgreSQL: a connection idle past `IDLE_PING_S` is pinged and, dead,
replaced before a request uses it (and the new one is not pinged); a connection back a moment
ago is used without a ping."""

from __future__ import annotations

import time

from helpers.postgres import fresh_postgres
from perceptlab.server.store.db import IDLE_PING_S, make_engine
from sqlalchemy import create_engine, text


def test_an_idle_dead_connection_is_replaced_and_a_busy_one_is_not_pinged(postgres_server):
    url, drop = fresh_postgres(postgres_server)
    engine = make_engine(url, pool_size=1)
    admin = create_engine(postgres_server, isolation_level="AUTOCOMMIT")
    pings: list[str] = []
    try:
        with engine.connect() as connection:
            first = connection.scalar(text("select pg_backend_pid()"))
        original = engine.dialect.do_ping

        def counted(dbapi_connection):
            pings.append("ping")
            return original(dbapi_connection)

        engine.dialect.do_ping = counted
        with engine.connect() as connection:  # back a moment ago: no ping, the same backend
            assert connection.scalar(text("select pg_backend_pid()")) == first
        assert pings == []
        with admin.connect() as connection:
            connection.execute(text("select pg_terminate_backend(:pid)"), {"pid": first})
        time.sleep(IDLE_PING_S + 0.2)
        with engine.connect() as connection:  # idle: pinged, found dead, replaced
            assert connection.scalar(text("select 1")) == 1
            assert connection.scalar(text("select pg_backend_pid()")) != first
        assert pings == ["ping"]
    finally:
        engine.dispose()
        admin.dispose()
        drop()
