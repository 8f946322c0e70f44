"""A clip folder's build in progress, told to whoever reads the folder meanwhile.

A build writes each clip when it is rendered, then pads every clip to one size (:mod:`~.padding`)
and writes the manifest. A server that watches the folder and took the clips between the last
render and the padding would serve a set of clips that exists for a moment only (and whose sizes
still tell the levels apart). So :func:`~.build.build_clips` holds an exclusive lock on
``.build.lock`` in the folder while it writes, and :func:`being_built` tells a reader to wait for
the next look. The lock is ``flock(2)``'s: the system releases it when the build's process ends,
however it ends, so no stale lock outlives a killed build. A second build of the same folder
waits for the first. Where ``fcntl`` does not exist (Windows) there is no lock.
"""

from __future__ import annotations

import sys
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

try:
    import fcntl
except ImportError:  # Windows: no flock
    fcntl = None  # type: ignore[assignment]

__all__ = ["LOCK", "being_built", "building"]

LOCK = ".build.lock"  # hidden: not a clip, and the design watcher skips hidden files


@contextmanager
def building(folder: Path) -> Iterator[None]:
    """Hold the folder's build lock (waiting, and saying so, while another build holds it).

    Examples
    --------
    >>> import tempfile, pathlib
    >>> folder = pathlib.Path(tempfile.mkdtemp())
    >>> with building(folder):
    ...     being_built(folder)
    True
    >>> being_built(folder)
    False
    """
    folder.mkdir(parents=True, exist_ok=True)
    with (folder / LOCK).open("a") as lock:
        if fcntl is not None:
            try:
                fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                print(f"another build is writing to {folder}: waiting for it", file=sys.stderr)
                fcntl.flock(lock, fcntl.LOCK_EX)
        try:
            yield
        finally:
            if fcntl is not None:
                fcntl.flock(lock, fcntl.LOCK_UN)


def being_built(folder: Path) -> bool:
    """Whether a build (of this process or another) holds ``folder``'s lock now."""
    if fcntl is None:
        return False
    try:
        lock = (folder / LOCK).open("r")
    except OSError:  # no lock file: never built here, or not a folder
        return False
    with lock:
        try:
            fcntl.flock(lock, fcntl.LOCK_SH | fcntl.LOCK_NB)
        except BlockingIOError:
            return True
        fcntl.flock(lock, fcntl.LOCK_UN)
        return False
