"""Hot reload: the designs folder and every design's clip folder are watched while serving.

Each worker watches for itself (with `watchfiles`: inotify on Linux; set
``WATCHFILES_FORCE_POLLING=1`` where the folder is on a network file system) and calls
`Registry.reload` after each burst of changes, so an edited design or newly built clips are
served within about a second, with no restart. Versions are recorded in the database as at
start-up, so several workers or instances that see the same change agree on its number.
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
from perceptlab.server.catalog.registry import Registry
from perceptlab.server.design.adaptive import FOLDER as ADAPTIVE
from watchfiles import Change, DefaultFilter, awatch

log = logging.getLogger("perceptlab")
DEBOUNCE_MS = 300  # a clip build writes many files: one reload for the burst


class DesignChanges(DefaultFilter):
    """Changes that may change what is served: not the clips rendered on demand (under
    `adaptive/`, each new one found by the clip library when asked for, without a reload, and
    written while sessions run) nor the hidden temporary files a render writes first."""

    def __call__(self, change: Change, path: str) -> bool:
        parts = Path(path).parts
        if ADAPTIVE in parts[:-1] or parts[-1].startswith("."):
            return False
        return super().__call__(change, path)


async def watch(registry: Registry, stop: asyncio.Event) -> None:
    """Reload after changes until `stop` is set; watch anew when the set of folders changes
    (a design naming a new clip folder)."""
    while not stop.is_set():
        folders = await anyio.to_thread.run_sync(registry.watched)
        if not folders:
            return
        changes = awatch(
            *folders, watch_filter=DesignChanges(), stop_event=stop, debounce=DEBOUNCE_MS
        )
        async for _changes in changes:
            try:
                await anyio.to_thread.run_sync(registry.reload)
            except Exception:  # the database away for a moment: the next change tries again
                log.exception("reloading the designs failed")
            if await anyio.to_thread.run_sync(registry.watched) != folders:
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
