"""A version's clips, pinned by content: what a started session is served never changes.

When a version is recorded (`registry.py`) the published digest of every clip its design names
is stored with it (`ExperimentVersion.clip_pins`, file → digest, and `clip_dir`, the folder they
were in), and a version is its design text *and* those digests: clips rebuilt with other bytes
are a new version for newcomers, as an edited design is. A participant's clip URLs name their own
version's digests, and a digest is served from any folder a version of the experiment named, by
any file name a version pinned it under while that file still has those bytes, or from the copy
the folder keeps of it (`clip_store.py`). So moving ``clips.dir``, rebuilding or deleting clips
never changes the bytes behind a started session's URL: its clips are served as they were, or,
once no folder holds them (the folder itself deleted), not at all (404). A version whose clips
are gone takes no newcomers, and the dashboard says why (`Registry.problems`).

Clips rendered on demand for adaptive procedures are not pinned (they may not exist yet when the
version is recorded): they are served by file from the current folder (`ClipLibrary`), as are the
clips of versions recorded before pins existed.
"""

from __future__ import annotations

import hashlib
import json
import threading
import time
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, replace
from pathlib import Path

from perceptlab.server.catalog.clip_store import stored
from perceptlab.server.catalog.clips import CATCH_UP_S, MISSING, Clip, ClipLibrary
from perceptlab.server.design.adaptive import FOLDER
from perceptlab.server.store.models import Experiment, ExperimentVersion
from sqlalchemy import select
from sqlalchemy.orm import Session


@dataclass(frozen=True)
class Pins:
    """The clips one version serves: design file → digest, found in `folder` when recorded."""

    version_id: int
    number: int
    folder: Path
    digests: Mapping[str, str]

    @classmethod
    def of(cls, version: ExperimentVersion) -> Pins | None:
        """A stored version's pins; None for a version recorded before pins existed."""
        if version.clip_pins is None or version.clip_dir is None:
            return None
        digests = {str(file): str(digest) for file, digest in version.clip_pins.items()}
        return cls(version.id, version.number, Path(version.clip_dir), digests)


def stored_pins(session: Session, slug: str) -> list[Pins]:
    """The pins of every stored version of `slug` that has them."""
    versions = session.scalars(
        select(ExperimentVersion)
        .join(Experiment, ExperimentVersion.experiment_id == Experiment.id)
        .where(Experiment.slug == slug)
    )
    return [pins for version in versions if (pins := Pins.of(version)) is not None]


def pin(folder: ClipLibrary, files: Iterable[str]) -> dict[str, str]:
    """The digests of `files` as they are in `folder` now; adaptive clips and files missing
    are left out (the design loader refuses a design whose named clips are missing)."""
    digests = {}
    for file in files:
        clip = None if file.startswith(f"{FOLDER}/") else folder.current(file)
        if clip is not None:
            digests[file] = clip.digest
    return digests


def identity(text_sha256: str, digests: Mapping[str, str]) -> str:
    """What a version is (`ExperimentVersion.sha256`): its design text and its clips' bytes."""
    pinned = json.dumps(dict(sorted(digests.items())), separators=(",", ":"))
    return hashlib.sha256(f"{text_sha256}\n{pinned}".encode()).hexdigest()


def _name(file: str, digest: str) -> str:
    return digest + Path(file).suffix.lower()


class VersionedClips:
    """The clips one experiment serves: every version's pinned clips, by content, and the current
    folder's (`current`, for clips that are not pinned).

    `folder_of` gives the (shared, hash-caching) library of a folder; `refresh` reads every
    version's pins again, for a name this process has not seen pinned (a version another
    worker recorded a moment ago); it is asked at most every `CATCH_UP_S`.
    """

    def __init__(
        self,
        current: ClipLibrary,
        folder_of: Callable[[Path], ClipLibrary],
        refresh: Callable[[], list[Pins]] | None = None,
    ) -> None:
        self.current = current
        self._folder_of = folder_of
        self._refresh = refresh
        self._pins: dict[int, Pins] = {}
        self._files: dict[str, set[str]] = {}  # published name → the files pinned under it
        self._folders: list[Path] = [current.root]
        self._lock = threading.Lock()
        self._refreshed_at = -CATCH_UP_S

    @property
    def root(self) -> Path:
        return self.current.root

    def add(self, files: Iterable[str]) -> list[str]:
        return self.current.add(files)

    def pin(self, pins: Pins) -> None:
        """Serve a version's pinned clips."""
        with self._lock:
            self._pins[pins.version_id] = pins
            for file, digest in pins.digests.items():
                self._files.setdefault(_name(file, digest), set()).add(file)
            if pins.folder.resolve() not in self._folders:
                self._folders.append(pins.folder.resolve())

    def folders(self) -> list[Path]:
        """Every folder a version named (the current one first)."""
        return list(self._folders)

    def pinned(self) -> list[Pins]:
        return sorted(self._pins.values(), key=lambda pins: pins.number)

    def name(self, file: str, version: ExperimentVersion | int | None = None) -> str:
        """The published name of `file` in `version` (its pinned digest; :data:`MISSING` once no
        folder has those bytes); without a pin, the name of the current folder's file. A
        version id (not the row) names a version this process pinned: the one it serves."""
        pins = self._pins_of(version)
        if pins is None or file not in pins.digests:
            return self.current.name(file)
        name = _name(file, pins.digests[file])
        return name if self.locate(name) is not None else MISSING

    def find(self, name: str) -> Clip | None:
        """The clip published as `name`: pinned by a version and still somewhere with its bytes,
        or a file of the current folder that a design names."""
        found = self.locate(name) or self.current.find(name)
        if found is None and name not in self._files and self._refresh is not None:
            self._catch_up()
            found = self.locate(name)
        return found

    def seconds(self, file: str) -> float | None:
        return self.current.seconds(file)

    def clips(self) -> list[Clip]:
        return self.current.clips()

    def gone(self, version_id: int) -> list[str]:
        """The files of a version whose pinned bytes no folder has any more."""
        pins = self._pins.get(version_id)
        if pins is None:
            return []
        return sorted(
            file
            for file, digest in pins.digests.items()
            if self.locate(_name(file, digest)) is None
        )

    def _pins_of(self, version: ExperimentVersion | int | None) -> Pins | None:
        if version is None:
            return None
        if isinstance(version, int):
            return self._pins.get(version)
        known = self._pins.get(version.id)
        if known is None:
            known = Pins.of(version)
            if known is not None:
                self.pin(known)
        return known

    def locate(self, name: str) -> Clip | None:
        """Any folder's file, of those pinned under `name`, that still has these bytes, or else
        the copy a folder keeps of them."""
        files = sorted(self._files.get(name, ()))
        if not files:
            return None
        for folder in list(self._folders):
            library = self._folder_of(folder)
            for file in [*files, stored(name)]:
                clip = library.current(file)
                if clip is not None and clip.name == name:  # a copy: named as a design names it
                    return clip if file in files else replace(clip, file=files[0])
        return None

    def _catch_up(self) -> None:
        # Any unknown name asks for this (a probe too): a query at most a few times a second.
        with self._lock:
            if time.monotonic() - self._refreshed_at < CATCH_UP_S:
                return
            self._refreshed_at = time.monotonic()
        assert self._refresh is not None
        for pins in self._refresh():
            if pins.version_id not in self._pins:
                self.pin(pins)


def pinned_clips(session: Session, slug: str, current: ClipLibrary) -> tuple[list[Clip], list[str]]:
    """Every clip a stored version of `slug` pins, found by content in any folder a version
    named (`current` first), as `perceptlab clips publish` copies them; and the files of
    those versions found nowhere with their pinned bytes."""
    folders: dict[Path, ClipLibrary] = {current.root: current}
    clips = VersionedClips(current, lambda folder: folders.setdefault(folder, ClipLibrary(folder)))
    for pins in stored_pins(session, slug):
        clips.pin(pins)
    found: dict[str, Clip] = {}
    gone: set[str] = set()
    for pins in clips.pinned():
        for file, digest in pins.digests.items():
            clip = clips.locate(_name(file, digest))
            if clip is None:
                gone.add(file)
            else:
                found.setdefault(clip.name, clip)
    return list(found.values()), sorted(gone)
