"""Rate limits shared by every worker and instance: token buckets stored in the database, and the
refusals a process remembers so that a flood costs it no database work.

The buckets: session starts per client address (`limit_starts`, here), the calls one participant
token makes (`token_limits.py`), wrong admin tokens per address (`http/login_throttle.py`). All
live in one table (`start_limits`, by its first use), told apart by the key's family prefix.

Why the database and not Redis: it is the one service every deployment already has (SQLite for
one host, PostgreSQL for several), a bucket is touched rarely next to the responses of a session
(a start; a participant's calls a few at a time, `token_limits.LEASE`; a wrong admin token),
and one more round trip there costs less than a second service to run, secure and monitor.
What a flood sends after its bucket is empty is answered from the process's memory
(:class:`RefusedUntil`) until the Retry-After it was given has passed, with no database work.
Behind a reverse proxy the address is the participant's only when uvicorn trusts the proxy's
forwarded headers (`perceptlab serve --forwarded-allow-ips`).
"""

from __future__ import annotations

import random
import threading
import time
from collections.abc import Callable, Hashable
from dataclasses import dataclass
from typing import Any, cast

from perceptlab.server.participation.installation import installation_secret, keyed_hash
from perceptlab.server.refusal import Refusal
from perceptlab.server.store.models import StartLimit
from sqlalchemy import CursorResult, delete, insert, select, update
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session

# Remembered refusals beyond this many: the expired ones are forgotten (each lasts seconds).
MAX_REMEMBERED = 10_000


@dataclass(frozen=True)
class Limit:
    """A bucket of `burst` tokens refilling at `per_minute`."""

    per_minute: float
    burst: int


def take(
    session: Session,
    key: str,
    per_minute: float,
    burst: int,
    *,
    want: int = 1,
    now: float | None = None,
) -> tuple[int, float]:
    """Take up to `want` tokens from the bucket `key` ("FAMILY:ID"; full when new) and commit:
    (tokens taken, 0.0), or (0, seconds until the bucket has one) when it has less than one.

    The bucket holds `burst` tokens and refills at `per_minute`. The session must hold no other
    pending work: it is committed (or, on a race for a new bucket, rolled back and retried).
    """
    now = time.time() if now is None else now
    rate = per_minute / 60.0
    # Write first, read second: the update takes the row's write lock (PostgreSQL) or the
    # database's (SQLite), so concurrent takes of one bucket queue instead of racing.
    touched = cast(
        "CursorResult[Any]",
        session.execute(update(StartLimit).where(StartLimit.key == key).values(at=StartLimit.at)),
    )
    if touched.rowcount == 0:
        taken = min(want, burst)
        try:
            session.execute(insert(StartLimit).values(key=key, tokens=burst - taken, at=now))
            session.commit()
            return taken, 0.0
        except IntegrityError:  # another worker made the row at the same moment
            session.rollback()
            return take(session, key, per_minute, burst, want=want, now=now)
    tokens, at = session.execute(
        select(StartLimit.tokens, StartLimit.at).where(StartLimit.key == key)
    ).one()
    tokens = min(float(burst), tokens + max(0.0, now - at) * rate)
    taken = min(want, int(tokens))
    wait = 0.0 if taken else (1 - tokens) / rate
    session.execute(
        update(StartLimit).where(StartLimit.key == key).values(tokens=tokens - taken, at=now)
    )
    if random.random() < 0.01:  # now and then, forget this family's buckets that are full again
        family = key.partition(":")[0] + ":"
        session.execute(
            delete(StartLimit).where(
                StartLimit.key.startswith(family, autoescape=True),
                StartLimit.at < now - burst / rate,
            )
        )
    session.commit()
    return taken, wait


def take_start(
    session: Session, address: str, per_minute: float, burst: int, now: float | None = None
) -> float:
    """0 if a start from `address` is allowed (and counted), else the seconds until one will be.

    Commits. The bucket holds `burst` starts and refills at `per_minute`.
    """
    key = "s:" + keyed_hash(installation_secret(session), "start", address)
    return take(session, key, per_minute, burst, now=now)[1]


def limit_starts(
    session: Session, address: str, per_minute: float, burst: int, exempt: frozenset[str]
) -> None:
    """Refuse (rate_limited, with Retry-After) a start past the address's limit."""
    if address in exempt:
        return
    wait = take_start(session, address, per_minute, burst)
    if wait:
        raise Refusal(
            "rate_limited",
            "client",
            f"too many sessions started from this address; try again in {max(1, round(wait))} s",
            retry_after=wait,
        )


class RefusedUntil:
    """What this process refused, by key, and until when: asked again before then, it refuses
    again from memory. Sound, because a bucket refills no faster than the wait it gave; another
    worker's takes can only make the real wait longer. Thread-safe (the database work runs in
    worker threads, the check on the event loop)."""

    def __init__(self, clock: Callable[[], float] = time.monotonic) -> None:
        self.clock = clock
        self._until: dict[Hashable, float] = {}
        self._lock = threading.Lock()

    def remember(self, key: Hashable, wait: float) -> None:
        now = self.clock()
        with self._lock:
            if len(self._until) >= MAX_REMEMBERED:
                self._until = {k: t for k, t in self._until.items() if t > now}
            self._until[key] = now + wait

    def __len__(self) -> int:
        return len(self._until)

    def wait(self, key: Hashable) -> float:
        """Seconds this key is still refused for; 0.0 when it is not."""
        until = self._until.get(key)
        if until is None:
            return 0.0
        left = until - self.clock()
        if left > 0:
            return left
        with self._lock:
            if self._until.get(key) == until:
                del self._until[key]
        return 0.0
