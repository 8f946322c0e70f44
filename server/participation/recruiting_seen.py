"""The recruiting state a study's page last read, kept for a moment so that other pages need no
database work at all.

A study's first page says whether it takes newcomers (`entry.py`). Read from the experiment's
row on every load, that is a database thread and a connection for each page; under load the
page's wait for them is most of what it costs. So a page takes the state another page of this
process read less than `RECENT_S` ago. A pause or close made elsewhere (the command line,
another worker or instance) then shows on pages at most that much later; the start reads the row
itself, as ever, and refuses with the pause's message, which the page shows: what a person who
loaded the page a moment before the pause sees anyway. A change made through this process (its
dashboard) is seen at once.
"""

from __future__ import annotations

import time
from collections.abc import Callable

from perceptlab.server.participation.recruiting import State

# Seconds a page may take the state another page read.
RECENT_S = 1.0


class RecruitingSeen:
    """By experiment id, the state last read and when (thread-safe: each call is one dict
    operation)."""

    def __init__(self, max_age: float = RECENT_S, clock: Callable[[], float] = time.monotonic):
        self.max_age, self.clock = max_age, clock
        self._seen: dict[int, tuple[float, State]] = {}

    def get(self, experiment_id: int) -> State | None:
        """The state read less than `max_age` ago, or None."""
        seen = self._seen.get(experiment_id)
        if seen is None or self.clock() - seen[0] >= self.max_age:
            return None
        return seen[1]

    def put(self, experiment_id: int, state: State) -> None:
        self._seen[experiment_id] = (self.clock(), state)
