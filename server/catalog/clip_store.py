"""A copy of every pinned clip, kept in its clip folder under its published name.

When a version pins its clips (`pins.py`) each one is copied into ``.pinned/`` in the folder
they are in, under its content-addressed name (once: a name is its content, so a clip shared by
versions is kept once). Rebuilding a clip or deleting its file then leaves the bytes a version
pinned, and a session started on it is still served them; deleting the folder itself deletes the
copies too, and the version's clips are gone. Every copy is checked against its name when served
(`ClipLibrary.current` hashes it), so a damaged copy is never served as the clip. A folder that
cannot be written (mounted read-only) keeps no copies: its clips are served while the files are.
"""

from __future__ import annotations

import logging
import os
import secrets
import shutil

from perceptlab.server.catalog.clips import STORE, Clip, ClipLibrary

log = logging.getLogger("perceptlab")


def stored(name: str) -> str:
    """The file, relative to a clip folder, that keeps the clip published as `name`."""
    return f"{STORE}/{name}"


def keep(folder: ClipLibrary, digests: dict[str, str]) -> None:
    """Copy each clip of `digests` (file → digest) into `folder`'s store, unless it is there."""
    for file, digest in digests.items():
        clip = folder.current(file)
        if clip is None or clip.digest != digest:
            continue
        kept = folder.current(stored(clip.name))
        if kept is not None and kept.name == clip.name:
            continue
        try:
            _copy(folder, clip)
        except OSError as error:  # read-only or full: served while the files themselves are
            log.warning("pinned clips not kept in %s: %s", folder.root / STORE, error)
            return


def _copy(folder: ClipLibrary, clip: Clip) -> None:
    target = folder.root / stored(clip.name)
    target.parent.mkdir(exist_ok=True)
    # Under a temporary name, then renamed: another worker may keep the same clip at once.
    part = target.with_name(f".{clip.name}.{os.getpid()}-{secrets.token_hex(4)}")
    try:
        shutil.copyfile(clip.path, part)
        os.replace(part, target)
    finally:
        part.unlink(missing_ok=True)
