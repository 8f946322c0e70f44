"""Engine, sessions, and the rule that keeps the server from stalling under load.

**A request never holds a database connection while it waits for a thread.** Every piece of
database work runs through :meth:`Database.run`: one worker-thread hop that opens a Session,
does the work (reads, checks, writes, commit) and closes it, returning the connection before the
thread is given back (:meth:`Database.run_autocommit` likewise, on a Core connection in
autocommit, for the one-statement save of a response). Database work has its own thread limit,
equal to the connection pool, so a thread that runs it always finds a connection: the pool never
waits, and nothing waits on the 30-second pool timeout (the old failure: threads waiting for
connections held by requests that waited for threads). Past `queue` waiting requests the server
answers a quick 503 with `Retry-After`, which the page's outbox honours. While every thread is
busy, work a person waits on is let in first (`gate.py`).

SQLite runs in WAL mode so readers never block the one writer.

**No statement's values reach a log.** Every engine is made with ``hide_parameters``: a database
error's message (logged when the database restarts, fails over or deadlocks) carries the SQL
but never its ``[parameters: ...]``, which hold participant tokens, panel ids and answers.
SQLite deletes with ``secure_delete`` (freed pages are zeroed) and :func:`checkpoint` folds the
WAL back into the file and truncates it, so an erasure leaves no copy in either.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any, TypeVar

import anyio
import anyio.to_thread
from perceptlab.server.refusal import Refusal
from perceptlab.server.store.gate import Gate
from sqlalchemy import Connection, Engine, create_engine, event, text
from sqlalchemy.exc import DisconnectionError
from sqlalchemy.orm import Session, sessionmaker

T = TypeVar("T")
# Seconds a checkout may wait when the pool is used outside `Database.run` (the CLI, startup).
POOL_TIMEOUT_S = 5
# A pooled connection idle this long (seconds) is pinged before use (see `_ping_when_idle`).
IDLE_PING_S = 1.0


def make_engine(url: str, pool_size: int = 10) -> Engine:
    """An engine whose pool holds `pool_size` connections (plus a few for startup and tools)."""
    if url.startswith("postgresql://"):
        url = "postgresql+psycopg://" + url.removeprefix("postgresql://")
    pool: dict[str, Any] = {
        "pool_size": pool_size,
        "max_overflow": 4,
        "pool_timeout": POOL_TIMEOUT_S,
    }
    if url.startswith("sqlite"):
        if ":memory:" in url or url in ("sqlite://", "sqlite:///"):
            pool = {}  # one shared connection: its own pool class
        engine = create_engine(
            url,
            connect_args={"timeout": 30, "check_same_thread": False},
            hide_parameters=True,
            **pool,
        )
        event.listen(engine, "connect", _sqlite_pragmas)
        return engine
    engine = create_engine(url, hide_parameters=True, **pool)
    _ping_when_idle(engine)
    return engine


def _ping_when_idle(engine: Engine) -> None:
    """Check a pooled connection before use only if it sat idle for `IDLE_PING_S` or more.

    SQLAlchemy's `pool_pre_ping` pings on every checkout: a round trip more on each request.
    A connection back in the pool a moment ago is almost surely alive, so under load no ping
    is sent; after a pause (the database may have restarted meanwhile) it is, and a dead
    connection is replaced before the request uses it. The rare request that meets a
    connection that died within the last second fails with a database error, answered 503 with
    Retry-After (nothing is stored, the page retries), and SQLAlchemy then replaces every
    connection of the pool that predates the failure.
    """

    @event.listens_for(engine, "connect")  # a new connection needs no ping
    @event.listens_for(engine, "checkin")
    def _checked_in(_dbapi_connection: Any, record: Any) -> None:
        record.info["checked_in_at"] = time.monotonic()

    @event.listens_for(engine, "checkout")
    def _checked_out(dbapi_connection: Any, record: Any, _proxy: Any) -> None:
        if time.monotonic() - record.info.get("checked_in_at", -IDLE_PING_S) < IDLE_PING_S:
            return
        try:
            alive = engine.dialect.do_ping(dbapi_connection)
        except engine.dialect.loaded_dbapi.Error as error:
            raise DisconnectionError(str(error)) from error
        if not alive:
            raise DisconnectionError("the connection did not answer a ping")


def _sqlite_pragmas(connection: Any, _record: Any) -> None:
    cursor = connection.cursor()
    cursor.execute("PRAGMA journal_mode=WAL")
    cursor.execute("PRAGMA synchronous=FULL")
    cursor.execute("PRAGMA foreign_keys=ON")
    cursor.execute("PRAGMA busy_timeout=30000")
    # An erased person's rows are overwritten with zeros, not left in free pages of the file.
    cursor.execute("PRAGMA secure_delete=ON")
    cursor.close()


def checkpoint(connection: Session | Connection) -> bool:
    """After an erasure: on SQLite, copy the WAL into the database file and truncate it, so the
    erased rows' old pages (kept in the WAL until a checkpoint) are gone from disk; nothing on
    PostgreSQL. Call it once the erasure is committed. Returns False when another connection's
    open transaction kept the checkpoint from finishing within the busy timeout (the WAL is then
    emptied by a later checkpoint)."""
    bind = connection.get_bind() if isinstance(connection, Session) else connection
    if bind.dialect.name != "sqlite":
        return True
    busy = connection.execute(text("PRAGMA wal_checkpoint(TRUNCATE)")).scalar()
    return busy == 0


def make_sessionmaker(engine: Engine) -> sessionmaker[Session]:
    return sessionmaker(engine, expire_on_commit=False)


class Database:
    """Runs database work in worker threads, one Session per call (see the module's notes)."""

    def __init__(self, engine: Engine, threads: int, queue: int) -> None:
        self.engine, self.threads, self.queue = engine, threads, queue
        self.sessions = make_sessionmaker(engine)
        # Each statement its own transaction: a single-statement write then costs one round
        # trip, without BEGIN and COMMIT (see `run_autocommit`).
        self.autocommit = engine.execution_options(isolation_level="AUTOCOMMIT")
        self.gate = Gate(threads)  # who gets a thread next (gate.py)
        self._limiter: anyio.CapacityLimiter | None = None

    @property
    def limiter(self) -> anyio.CapacityLimiter:
        # The threads themselves; the gate lets no more work in than there are. Made on first
        # use, inside the event loop (anyio limiters belong to a running loop).
        if self._limiter is None:
            self._limiter = anyio.CapacityLimiter(self.threads)
        return self._limiter

    async def run(self, work: Callable[..., T], *args: Any, urgent: bool = False) -> T:
        """`work(session, *args)` in a worker thread; the session is closed before it returns.
        `urgent`: a person waits on it (the page, a start), so it goes ahead of waiting work
        no one waits on (answers and events, which wait in the page's outbox)."""
        return await self._run(self._in_session, work, args, urgent)

    async def run_autocommit(self, work: Callable[..., T], *args: Any, urgent: bool = False) -> T:
        """`work(connection, *args)` in a worker thread, on a Core connection where every
        statement commits on its own (no transaction around them, no Session): for work whose
        one write is one statement, durable as soon as it returns. The connection is back in
        the pool before this returns."""
        return await self._run(self._in_autocommit, work, args, urgent)

    def _in_session(self, work: Callable[..., T], args: tuple[Any, ...]) -> T:
        with self.sessions() as session:
            return work(session, *args)

    def _in_autocommit(self, work: Callable[..., T], args: tuple[Any, ...]) -> T:
        with self.autocommit.connect() as connection:
            return work(connection, *args)

    async def _run(
        self,
        in_thread: Callable[..., T],
        work: Callable[..., T],
        args: tuple[Any, ...],
        urgent: bool,
    ) -> T:
        if self.gate.waiting >= self.queue:
            raise Refusal(
                "unavailable",
                "server",
                "the study server is busy right now; your answers are kept, try again shortly",
                retry_after=1,
            )
        async with self.gate.enter(urgent):
            return await anyio.to_thread.run_sync(in_thread, work, args, limiter=self.limiter)
