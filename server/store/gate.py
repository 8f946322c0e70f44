"""The database threads' gate: at most `capacity` pieces of work at once, the waiting ones let in
by urgency, then in order of arrival.

A person waits on some requests: the page, the session's start, its state, its completion. Others
no one waits on: an answer or an event leaves the page's outbox while the next trial is already
showing, and the outbox retries it. When every database thread is busy, the work a person waits
on goes first, so a newcomer's start does not queue behind other participants' answers (they are
in their outboxes meanwhile). Nothing is dropped or reordered within a kind; a burst of urgent
work can only delay answers, which are few per person and never lost.
"""

from __future__ import annotations

from collections import deque

import anyio


class Gate:
    """A capacity limit whose waiters are served urgent first, each kind first come first
    served. Use `async with gate.enter(urgent):` inside one event loop."""

    def __init__(self, capacity: int) -> None:
        self.capacity = capacity
        self.busy = 0
        self._waiting: tuple[deque[anyio.Event], deque[anyio.Event]] = (deque(), deque())

    @property
    def waiting(self) -> int:
        return len(self._waiting[0]) + len(self._waiting[1])

    def enter(self, urgent: bool = False) -> _Entry:
        return _Entry(self, urgent)

    async def _acquire(self, urgent: bool) -> None:
        if self.busy < self.capacity and not self.waiting:
            self.busy += 1
            return
        turn = anyio.Event()
        queue = self._waiting[0 if urgent else 1]
        queue.append(turn)
        try:
            await turn.wait()
        except BaseException:  # cancelled while waiting
            if turn.is_set():  # let in meanwhile: its place goes to the next
                self._release()
            else:
                queue.remove(turn)
            raise
        # `_release` handed this waiter its place: `busy` already counts it.

    def _release(self) -> None:
        for queue in self._waiting:
            if queue:
                queue.popleft().set()  # the place passes on; `busy` stays
                return
        self.busy -= 1


class _Entry:
    def __init__(self, gate: Gate, urgent: bool) -> None:
        self.gate, self.urgent = gate, urgent

    async def __aenter__(self) -> None:
        await self.gate._acquire(self.urgent)

    async def __aexit__(self, *_: object) -> None:
        self.gate._release()
