"""Wrong admin tokens, throttled per client address.

Each wrong token offered (the login form, or a program's `Authorization: Bearer`) takes one from
the address's bucket in the database (`perceptlab.server.trust.limits`), shared by every
worker and instance; once it is empty, every token offered from that address is refused (429,
Retry-After) until it refills, the right one too: otherwise the refusals themselves would
say which guess was right. The process remembers the refusal, so while it lasts a guess costs
no database work. A right token costs nothing (no database work); a valid session cookie is
never throttled, so an experimenter already logged in keeps the dashboard while someone at the
same address guesses. The addresses of `PERCEPTLAB_RATE_LIMIT_EXEMPT` are not exempt here.
"""

from __future__ import annotations

import time
from collections.abc import Callable

from perceptlab.server.participation.installation import installation_secret, keyed_hash
from perceptlab.server.refusal import Refusal
from perceptlab.server.store.db import Database
from perceptlab.server.trust.limits import Limit, RefusedUntil, take
from sqlalchemy.orm import Session

# An experimenter mistyping the token a few times never meets it; a guesser gets 5 a minute.
LOGIN_LIMIT = Limit(per_minute=5, burst=10)


def refusal(wait: float) -> Refusal:
    return Refusal(
        "rate_limited",
        "token",
        f"too many wrong admin tokens from this address; try again in {max(1, round(wait))} s",
        retry_after=wait,
    )


class LoginThrottle:
    def __init__(
        self, db: Database, limit: Limit = LOGIN_LIMIT, clock: Callable[[], float] = time.time
    ) -> None:
        self.db, self.limit, self.clock = db, limit, clock
        self.refused = RefusedUntil(clock)

    def check(self, address: str) -> None:
        """Refuse any token from an address whose wrong ones are past the limit."""
        wait = self.refused.wait(address)
        if wait:
            raise refusal(wait)

    async def failed(self, address: str) -> None:
        """Count a wrong token from `address`; refuse it (429) once past the limit."""
        wait = await self.db.run(self._take, address)
        if wait:
            self.refused.remember(address, wait)
            raise refusal(wait)

    def _take(self, session: Session, address: str) -> float:
        key = "a:" + keyed_hash(installation_secret(session), "admin login", address)
        return take(session, key, self.limit.per_minute, self.limit.burst, now=self.clock())[1]
