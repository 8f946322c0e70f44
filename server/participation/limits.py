"""A limit on session starts per client, shared by every worker and instance: a token bucket
per client address, stored in the database.

Why the database and not Redis: it is the one service every deployment already has (SQLite for
one host, PostgreSQL for several), a start is rare next to the responses of a session, and one
more round trip on a start costs less than a second service to run, secure and monitor.
Behind a reverse proxy the address is the participant's only when uvicorn trusts the proxy's
forwarded headers (`perceptlab serve --forwarded-allow-ips`).
"""

from __future__ import annotations

import random
import time

from perceptlab.server.participation.installation import installation_secret, keyed_hash
from perceptlab.server.refusal import Refusal
from perceptlab.server.store.models import StartLimit
from sqlalchemy import delete, insert, select, update
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session


def take_start(
    session: Session, address: str, per_minute: float, burst: int, now: float | None = None
) -> float:
    """0 if a start from `address` is allowed (and counted), else the seconds until one will be.

    Commits. The bucket holds `burst` starts and refills at `per_minute`.
    """
    now = time.time() if now is None else now
    rate = per_minute / 60.0
    key = keyed_hash(installation_secret(session), "start", address)
    # Write first, read second: the update takes the row's write lock (PostgreSQL) or the
    # database's (SQLite), so concurrent starts from one address queue instead of racing.
    touched = session.execute(
        update(StartLimit).where(StartLimit.key == key).values(at=StartLimit.at)
    )
    if touched.rowcount == 0:
        try:
            session.execute(insert(StartLimit).values(key=key, tokens=burst - 1.0, at=now))
            session.commit()
            return 0.0
        except IntegrityError:  # another worker made the row at the same moment
            session.rollback()
            return take_start(session, address, per_minute, burst, now)
    tokens, at = session.execute(
        select(StartLimit.tokens, StartLimit.at).where(StartLimit.key == key)
    ).one()
    tokens = min(float(burst), tokens + max(0.0, now - at) * rate)
    wait = 0.0 if tokens >= 1 else (1 - tokens) / rate
    left = tokens - 1 if tokens >= 1 else tokens
    session.execute(update(StartLimit).where(StartLimit.key == key).values(tokens=left, at=now))
    if random.random() < 0.01:  # now and then, forget buckets that are full again
        session.execute(delete(StartLimit).where(StartLimit.at < now - burst / rate))
    session.commit()
    return wait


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
