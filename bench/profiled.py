"""`perceptlab ARGS` under cProfile on every thread (the event loop's and the database
threads'), its statistics merged and written to OUT when the process exits (after a SIGTERM's
graceful shutdown too): `bench/cpu.py --profile OUT` starts the server so.

    .venv/bin/python bench/profiled.py OUT serve --port 8000 ...

Read them with `python -m pstats OUT` (`sort tottime`, `stats 40`). Times are each thread's CPU
time (waits are not counted); cProfile roughly doubles the CPU each call costs, so the
statistics say where the time goes, not how much a request takes.
"""

from __future__ import annotations

import atexit
import cProfile
import pstats
import signal
import sys
import threading
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

_profiles: list[cProfile.Profile] = []


def _profile() -> cProfile.Profile:
    # Each thread's own CPU time: the time a thread waits (for a lock, the database, the
    # selector) is not counted.
    profile = cProfile.Profile(time.thread_time)
    _profiles.append(profile)
    return profile


def _start_in_thread(*_: object) -> None:
    """threading's hook, called once in each new thread (anyio's workers too, whose class
    has its own `run`): it replaces itself with that thread's profiler."""
    _profile().enable()


def _write(out: Path) -> None:
    stats = None
    for profile in _profiles:
        profile.snapshot_stats()  # works from any thread (disable() acts on the caller's only)
        if not profile.stats:
            continue
        if stats is None:
            stats = pstats.Stats(profile)
        else:
            stats.add(profile)
    if stats is not None:
        stats.dump_stats(out)


def main() -> int:
    out = Path(sys.argv[1])
    threading.setprofile(_start_in_thread)
    main_profile = _profile()
    atexit.register(_write, out)
    # uvicorn re-raises the SIGTERM it handled once it has shut down: exit then, not die of it,
    # so that atexit writes the statistics.
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(0))
    from perceptlab.server.cli import main as cli

    main_profile.enable()
    try:
        return cli(sys.argv[2:])
    finally:
        main_profile.disable()


if __name__ == "__main__":
    sys.exit(main())
