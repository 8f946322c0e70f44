"""Hot reload: the designs folder and every design's clip folder are watched while serving.

Each worker watches for itself (with `watchfiles`: inotify on Linux; set
``WATCHFILES_FORCE_POLLING=1`` where the folder is on a network file system) and calls
`Registry.reload` after each burst of changes, so an edited design or newly built clips are
served within about a second, with no restart. A folder that does not exist yet (the clip folder
of a design whose clips are not built) cannot be watched: whether it has appeared is checked
every `TICK_S`, and once it has it is watched, and the folders are read once more a tick after
each watch begins (what changed before it began was seen by no one), and every tick while a
build holds a clip folder (the registry waits for its padded clips). Versions are recorded in
the database as at start-up, so several workers or instances that see the same change agree on
its number.
Off with ``PERCEPTLAB_WATCH_DESIGNS=false``; the dashboard's *Reload designs* still works.
"""

from __future__ import annotations

import asyncio
import logging
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from pathlib import Path

import anyio.to_thread
from fastapi import FastAPI
from perceptlab.server.catalog.clips import STORE
from perceptlab.server.catalog.registry import Registry
from perceptlab.server.design.adaptive import FOLDER as ADAPTIVE
from watchfiles import Change, DefaultFilter, awatch

log = logging.getLogger("perceptlab")
DEBOUNCE_MS = 300  # a clip build writes many files: one reload for the burst
TICK_S = 1.0  # how often folders that do not exist yet are looked for (a stat each)


class DesignChanges(DefaultFilter):
    """Changes that may change what is served: not the clips rendered on demand (under
    `adaptive/`, each new one found by the clip library when asked for, without a reload, and
    written while sessions run), the copies of pinned clips (`clip_store.py`), nor the hidden
    temporary files a render writes first."""

    def __call__(self, change: Change, path: str) -> bool:
        parts = Path(path).parts
        if {ADAPTIVE, STORE} & set(parts[:-1]) or parts[-1].startswith("."):
            return False
        return super().__call__(change, path)


async def watch(registry: Registry, stop: asyncio.Event) -> None:
    """Reload after changes until `stop` is set; watch anew when the set of folders changes
    (a design naming a new clip folder, a folder that did not exist appearing)."""
    while not stop.is_set():
        wanted = await anyio.to_thread.run_sync(registry.wanted)
        folders = [folder for folder in wanted if folder.is_dir()]
        awaited = [folder for folder in wanted if not folder.is_dir()]
        if not folders:
            return
        changes = awatch(
            *folders,
            watch_filter=DesignChanges(),
            stop_event=stop,
            debounce=DEBOUNCE_MS,
            rust_timeout=int(TICK_S * 1000),
            yield_on_timeout=True,  # an empty batch: a tick
        )
        unseen = True  # what changed between the last reload and this watch's start
        async for batch in changes:
            due = unseen or registry.deferred or any(folder.is_dir() for folder in awaited)
            if not batch and not due:  # a tick with nothing to read again
                continue
            unseen = False
            try:
                await anyio.to_thread.run_sync(registry.reload)
            except Exception:  # the database away for a moment: the next change tries again
                log.exception("reloading the designs failed")
            now = await anyio.to_thread.run_sync(registry.wanted)
            if now != wanted or [folder for folder in now if folder.is_dir()] != folders:
                break


@asynccontextmanager
async def watching(app: FastAPI) -> AsyncIterator[None]:
    """The app's lifespan: the watcher runs while the app serves."""
    if not app.state.settings.watch_designs:
        yield
        return
    stop = asyncio.Event()
    task = asyncio.create_task(watch(app.state.registry, stop))
    try:
        yield
    finally:
        stop.set()
        await task
