"""The database threads' gate (`store/gate.py`): no more work in than its capacity; while it is
full, work a person waits on is let in before work no one waits on, each kind in order of
arrival; a waiter cancelled before its turn leaves no trace."""

from __future__ import annotations

import threading

import anyio
from perceptlab.server.store.db import Database, make_engine
from perceptlab.server.store.gate import Gate


async def _enter(gate: Gate, name: str, urgent: bool, order: list[str], hold: anyio.Event) -> None:
    async with gate.enter(urgent):
        order.append(name)
        await hold.wait()


def test_urgent_waiters_go_first_and_each_kind_in_order() -> None:
    order: list[str] = []

    async def main() -> None:
        gate, hold, go = Gate(1), anyio.Event(), anyio.Event()
        async with anyio.create_task_group() as tasks:
            tasks.start_soon(_enter, gate, "holder", False, order, hold)
            await anyio.wait_all_tasks_blocked()
            for name, urgent in [("a", False), ("b", False), ("u1", True), ("u2", True)]:
                tasks.start_soon(_enter, gate, name, urgent, order, go)
                await anyio.wait_all_tasks_blocked()
            assert (gate.busy, gate.waiting) == (1, 4)  # one in, four waiting
            hold.set()
            go.set()
        assert (gate.busy, gate.waiting) == (0, 0)

    anyio.run(main)
    assert order == ["holder", "u1", "u2", "a", "b"]


def test_a_waiter_cancelled_before_its_turn_leaves_no_trace() -> None:
    order: list[str] = []

    async def main() -> None:
        gate, hold = Gate(1), anyio.Event()
        async with anyio.create_task_group() as tasks:
            tasks.start_soon(_enter, gate, "holder", False, order, hold)
            await anyio.wait_all_tasks_blocked()
            with anyio.move_on_after(0.05):  # gives up waiting
                await _enter(gate, "impatient", True, order, hold)
            assert gate.waiting == 0
            tasks.start_soon(_enter, gate, "patient", False, order, hold)
            await anyio.wait_all_tasks_blocked()
            hold.set()
        assert (gate.busy, gate.waiting) == (0, 0)

    anyio.run(main)
    assert order == ["holder", "patient"]


def test_the_database_lets_urgent_work_in_first(tmp_path) -> None:
    """`Database.run(..., urgent=True)` takes the gate's urgent turn: with one thread busy, a
    start asked for after two answers runs before them."""
    engine = make_engine(f"sqlite:///{tmp_path / 'gate.db'}", pool_size=1)
    db = Database(engine, threads=1, queue=100)
    release, ran = threading.Event(), []

    def work(_session, name: str) -> None:
        if name == "busy":
            release.wait(10)
        ran.append(name)

    async def main() -> None:
        async with anyio.create_task_group() as tasks:
            tasks.start_soon(db.run, work, "busy")
            await anyio.sleep(0.05)  # in its thread, holding the only one
            tasks.start_soon(db.run, work, "answer 1")
            tasks.start_soon(db.run_autocommit, work, "answer 2")
            await anyio.wait_all_tasks_blocked()
            tasks.start_soon(lambda: db.run(work, "start", urgent=True))
            await anyio.wait_all_tasks_blocked()
            assert db.gate.waiting == 3
            release.set()

    try:
        anyio.run(main)
    finally:
        engine.dispose()
    assert ran == ["busy", "start", "answer 1", "answer 2"]
