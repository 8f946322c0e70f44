"""Clips under opaque, content-addressed names, so that no URL tells a trial's condition.

A clip is published as the first 32 hex digits of the SHA-256 of its bytes plus its suffix
(``3f0a...9c.mp4``), whatever its file is called in the design (``ease-13-3.mp4``). Why a content
hash rather than an HMAC of version and stimulus under a per-installation secret:

- the name is a function of the bytes alone, so it cannot carry a level or a stimulus id, and
  it reveals nothing the served bytes do not (whoever could match the hash against clips of
  their own could match the bytes just as well);
- it changes exactly when the content does: ``Cache-Control: immutable`` is then true, a rebuilt
  clip gets a new URL, and an unchanged clip keeps its URL, and every cached copy, across design
  versions; an HMAC of version and stimulus would have to cover the bytes as well for that;
- every worker, every installation and ``perceptlab clips publish`` compute the same names
  with no secret to keep and share. (Per-participant aliases would defeat caching.)

Only the files a design names (stimuli, practice and catch trials, of every stored version) are
served, and the grid of its adaptive procedures' clips (`design.adaptive.grid_clips`); the
folder's ``manifest.csv``, the curve CSVs and any other file are not. An adaptive clip may be
missing when the design is loaded: it is rendered when a session needs it.
"""

from __future__ import annotations

import hashlib
import logging
import shutil
import struct
import threading
import time
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

from perceptlab.server.design.adaptive import FOLDER, grid_clips
from perceptlab.server.design.schema import Design

log = logging.getLogger("perceptlab")

HASH_DIGITS = 32  # 128 bits: no two clips collide
MISSING = "missing"  # the name given to a clip whose file is gone: it is never served
CACHE_CONTROL = "public, max-age=31536000, immutable"
CATCH_UP_S = 0.2  # how often unknown names look for clips rendered by other processes
STORE = ".pinned"  # where a clip folder keeps a copy of each pinned clip (`clip_store.py`)


@dataclass(frozen=True)
class Clip:
    """One clip file as it is on disk now, and the name it is published under."""

    file: str  # as the design names it, relative to the clip folder
    path: Path
    digest: str  # HASH_DIGITS hex digits of the content's SHA-256
    size: int
    mtime_ns: int
    seconds: float | None  # the duration the file declares (MP4 only), None if unknown

    @property
    def name(self) -> str:
        return self.digest + Path(self.file).suffix.lower()

    @property
    def headers(self) -> dict[str, str]:
        """Headers for the clip and for its 304: cached for good (the name is the content)."""
        return {"ETag": f'"{self.digest}"', "Cache-Control": CACHE_CONTROL}

    def matches(self, if_none_match: str | None) -> bool:
        """Whether an ``If-None-Match`` header names this clip's ETag (weakly compared)."""
        if not if_none_match:
            return False
        tags = {tag.strip().removeprefix("W/") for tag in if_none_match.split(",")}
        return "*" in tags or f'"{self.digest}"' in tags


def design_files(design: Design) -> list[str]:
    """Every clip file a design names: its stimuli, practice and catch trials, and every clip
    its adaptive procedures can ask for."""
    named = design.every_stimulus + grid_clips(design)
    return sorted({stimulus.file for stimulus in named})


class ClipLibrary:
    """The clips one experiment serves, by design file and by published name.

    A file is hashed once and again only when its size or modification time changes, so a clip
    rebuilt while the server runs gets its new name (and its old name stops being served).
    """

    def __init__(self, root: Path) -> None:
        self.root = root.resolve()
        self._by_file: dict[str, Clip] = {}
        self._by_name: dict[str, Clip] = {}
        self._paths: dict[str, Path] = {}  # design file -> its path inside the folder
        self._lock = threading.Lock()
        # Adaptive clips missing when added: another server process may render one, whose
        # name a page then asks this one for (`find`).
        self._later: set[str] = set()
        self._caught_up_at = -CATCH_UP_S

    def add(self, files: Iterable[str]) -> list[str]:
        """Serve these design files; return (and log) those missing on disk, not served."""
        missing = [file for file in files if self.current(file) is None]
        adaptive = [file for file in missing if file.startswith(f"{FOLDER}/")]
        with self._lock:
            self._later.update(adaptive)
        for file in missing:
            if not file.startswith(f"{FOLDER}/"):
                log.warning("clip file not found, not served: %s", self.root / file)
        if adaptive:  # expected where clips are rendered on demand: one line, not one per clip
            log.info(
                "%d adaptive clip(s) not built yet in %s: rendered when needed "
                "(with rendering off, `perceptlab stimuli build` builds them)",
                len(adaptive),
                self.root / FOLDER,
            )
        return missing

    def name(self, file: str) -> str:
        """The published name of a design file (:data:`MISSING` when the file is gone)."""
        clip = self.current(file)
        return clip.name if clip is not None else MISSING

    def find(self, name: str) -> Clip | None:
        """The clip published as `name`, if a design names it and its content still has it."""
        known = self._by_name.get(name)
        if known is None and self._later:
            self._catch_up()
            known = self._by_name.get(name)
        if known is None:
            return None
        clip = self.current(known.file)
        return clip if clip is not None and clip.name == name else None

    def _catch_up(self) -> None:
        """Name the adaptive clips rendered since they were added (here or by another
        process); each is hashed once, when it first appears."""
        with self._lock:
            # Any unknown name asks for this (a probe too): a stat per clip not yet rendered,
            # so at most a few times a second.
            if time.monotonic() - self._caught_up_at < CATCH_UP_S:
                return
            self._caught_up_at = time.monotonic()
            later = list(self._later)
        appeared = [file for file in later if self.current(file) is not None]
        with self._lock:
            self._later.difference_update(appeared)

    def seconds(self, file: str) -> float | None:
        clip = self.current(file)
        return clip.seconds if clip is not None else None

    def clips(self) -> list[Clip]:
        """Every clip served, by design file (not the copies of pinned clips)."""
        files = [file for file in sorted(self._by_file) if not file.startswith(f"{STORE}/")]
        return [self._by_file[file] for file in files]

    def current(self, file: str) -> Clip | None:
        """`file` as it is on disk now; None if it is missing or outside the clip folder."""
        path = self._paths.get(file)
        if path is None:
            path = (self.root / file).resolve()
            if not path.is_relative_to(self.root):
                return None
            # Resolved once per file (every start names its clips): its bytes are still
            # checked below on every call.
            self._paths[file] = path
        try:
            stat = path.stat()
        except OSError:
            return None
        known = self._by_file.get(file)
        if known is not None and (known.size, known.mtime_ns) == (stat.st_size, stat.st_mtime_ns):
            return known
        clip = Clip(file, path, _digest(path), stat.st_size, stat.st_mtime_ns, mp4_seconds(path))
        with self._lock:
            if known is not None and self._by_name.get(known.name) is known:
                del self._by_name[known.name]
            self._by_file[file] = clip
            self._by_name[clip.name] = clip
        return clip


def publish(clips: Iterable[Clip], target: Path) -> int:
    """Copy `clips` into `target` under their published names, as a CDN or a bucket serves
    them at ``PERCEPTLAB_CLIP_BASE_URL/{slug}/NAME``; return how many were copied (a file
    already there with the same size is left as it is: the name is the content)."""
    target.mkdir(parents=True, exist_ok=True)
    copied = 0
    for clip in clips:
        out = target / clip.name
        if out.is_file() and out.stat().st_size == clip.size:
            continue
        shutil.copyfile(clip.path, out)
        copied += 1
    return copied


def _digest(path: Path) -> str:
    sha = hashlib.sha256()
    with path.open("rb") as data:
        for chunk in iter(lambda: data.read(1 << 20), b""):
            sha.update(chunk)
    return sha.hexdigest()[:HASH_DIGITS]


def mp4_seconds(path: Path) -> float | None:
    """The duration an MP4 (ISO BMFF) file declares in its movie header, ``moov/mvhd``.

    None for other formats or a file without a readable header. The header gives
    ``duration / timescale`` seconds (ISO/IEC 14496-12, section 8.2.2).
    """
    try:
        with path.open("rb") as data:
            size = path.stat().st_size
            moov = _find_box(data, 0, size, b"moov")
            mvhd = moov and _find_box(data, moov[0], moov[1], b"mvhd")
            if not mvhd:
                return None
            data.seek(mvhd[0])
            header = data.read(32)
    except OSError:
        return None
    if len(header) < 20:
        return None
    if header[0] == 1:  # version 1: 64-bit times and duration
        if len(header) < 32:
            return None
        timescale, duration = struct.unpack(">IQ", header[20:32])
    else:
        timescale, duration = struct.unpack(">II", header[12:20])
    return duration / timescale if timescale else None


def _find_box(data, start: int, end: int, kind: bytes) -> tuple[int, int] | None:
    """The payload (start, end) of the first box of `kind` between `start` and `end`."""
    at = start
    while at + 8 <= end:
        data.seek(at)
        size, found = struct.unpack(">I4s", data.read(8))
        header = 8
        if size == 1:  # a 64-bit size follows the type
            (size,) = struct.unpack(">Q", data.read(8))
            header = 16
        elif size == 0:  # the box runs to the end of its container
            size = end - at
        if size < header:
            return None
        if found == kind:
            return at + header, min(at + size, end)
        at += size
    return None
