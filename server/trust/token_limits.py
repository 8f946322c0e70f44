"""Limits on what one participant token may call repeatedly: the page's events and heartbeats,
reads of the session's state and config, calibration and completion. Answers (ratings and
questionnaire answers) are never limited: an answer the page has must always be taken.

Each token has a bucket per kind of call (:data:`LIMITS`) in the database (`limits.py`), so
every worker and instance shares it. A worker takes :data:`LEASE` tokens at a time from it and
spends them from memory, so the limit costs one small committed write per `LEASE` calls, in the
thread hop that finds the participant (and none on the save of an answer). Once the bucket is
empty the call is refused (429, Retry-After) and the same call (method and path) is refused
from memory until then (`http/throttle.py` answers it before routing), so a flood costs no
database work. A token no participant has is refused as before (404) and remembered nowhere.

The numbers are well above what the page sends (`web/static/`): a heartbeat every 20 s and when
the page is shown again; an event per play (`played`, once a trial), per focus, visibility or
full-screen change and per clip failure; the state and config at a load or reload, and the
state after each adaptive trial.
A token that floods them adds at most `burst` + `per_minute` rows a minute (events: some
2 kB each at most, the schema's limit), and another worker's lease at most `LEASE` - 1 more.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from typing import Literal

from perceptlab.server.refusal import Refusal
from perceptlab.server.trust.limits import Limit, RefusedUntil, take
from sqlalchemy.orm import Session

CallKind = Literal["events", "heartbeats", "reads", "writes"]


LIMITS: dict[CallKind, Limit] = {
    "events": Limit(per_minute=120, burst=120),  # a played event per trial, and the others
    "heartbeats": Limit(per_minute=12, burst=20),
    "reads": Limit(per_minute=60, burst=60),  # an adaptive trial every second, sustained
    "writes": Limit(per_minute=10, burst=20),  # calibration and completion: once or twice
}
# Seconds a call refused from memory is held before it is answered (`http/throttle.py`).
HOLD_S = 1.0
# Tokens a worker takes from a shared bucket at once: one write per LEASE calls.
LEASE = 5
# Leases unspent this long (seconds) are forgotten when there are too many: that tab is gone.
LEASE_IDLE_S = 600.0
MAX_LEASES = 10_000


def refusal(wait: float) -> Refusal:
    """The one refusal of a call past its token's limit."""
    return Refusal(
        "rate_limited",
        "token",
        f"too many requests of this kind for this session; try again in {max(1, round(wait))} s",
        retry_after=wait,
    )


class TokenLimits:
    """One process's view of the participants' buckets: its unspent leases and the calls it
    refused. `charge` runs in the thread hop that found the participant; `wait` on the event
    loop, before a request is routed."""

    def __init__(
        self,
        limits: dict[CallKind, Limit] = LIMITS,
        lease: int = LEASE,
        clock: Callable[[], float] = time.time,
    ) -> None:
        # One clock for the buckets and the memory: the buckets' times are shared by processes
        # and hosts, so it is the wall clock.
        self.limits, self.lease, self.clock = limits, lease, clock
        self.hold_s = HOLD_S
        self.refused = RefusedUntil(clock)
        self._leases: dict[tuple[int, str], tuple[int, float]] = {}  # -> (left, taken at)
        self._lock = threading.Lock()

    def wait(self, method: str, path: str) -> float:
        """Seconds this very call is still refused for (0.0: route it)."""
        return self.refused.wait((method, path))

    def charge(
        self, session: Session, participant_id: int, kind: CallKind, method: str, path: str
    ) -> None:
        """Count one call of `kind` by this participant; refuse it past the limit. May commit
        (when a new lease is taken), so call it before the call's own work."""
        if self._spend(participant_id, kind):
            return
        limit = self.limits[kind]
        key = f"c:{kind}:{participant_id}"
        now = self.clock()
        taken, wait = take(session, key, limit.per_minute, limit.burst, want=self.lease, now=now)
        if not taken:
            self.refused.remember((method, path), wait)
            raise refusal(wait)
        with self._lock:
            if len(self._leases) >= MAX_LEASES:
                idle = now - LEASE_IDLE_S
                self._leases = {k: v for k, v in self._leases.items() if v[1] > idle}
            # Another thread of this process may have taken a lease meanwhile: keep both.
            left = self._leases.get((participant_id, kind), (0, now))[0]
            self._leases[(participant_id, kind)] = (left + taken - 1, now)

    def spend(self, participant_id: int, kind: CallKind) -> bool:
        """Count one call from this process's lease, if it has one left (no database work);
        False: the call must be charged (`charge`)."""
        return self._spend(participant_id, kind)

    def _spend(self, participant_id: int, kind: str) -> bool:
        with self._lock:
            left, at = self._leases.get((participant_id, kind), (0, 0.0))
            if left <= 0:
                return False
            self._leases[(participant_id, kind)] = (left - 1, at)
            return True
