"""The designs being served: loaded from the experiments folder and recorded as versions.

Each distinct design text, with the bytes of its clips, becomes a new `ExperimentVersion`; new
participants get the newest one and a participant stays on the version they started, whose
design and clips (pinned by content, `pins.py`) are kept in the database. Each experiment serves
the clips its versions name, under content-addressed names (`clips.py`).

`reload()` reads the folder again while serving (the watcher, `server/http/design_watch.py`,
calls it on every change, and so does the dashboard's *Reload designs*): an edited design
becomes a new version for new participants, and so do clips rebuilt with other bytes; a design
whose clips were missing is served once they are built (and not while a build still writes
them: `stimuli/pipeline/build_lock.py`). A design broken by an edit, or whose
file is removed, keeps being served as it was, and the problem is shown on the dashboard: a typo
saved in an editor must not stop a running study. So is a version whose pinned clips are gone.
"""

from __future__ import annotations

import logging
import threading
from dataclasses import dataclass
from pathlib import Path

from perceptlab.server.catalog.clip_store import keep
from perceptlab.server.catalog.clips import ClipLibrary, design_files
from perceptlab.server.catalog.pins import Pins, VersionedClips, identity, pin, stored_pins
from perceptlab.server.design.loading import DesignError, LoadedDesign, load_design
from perceptlab.server.design.schema import Design
from perceptlab.server.store.models import Experiment, ExperimentVersion, Participant
from perceptlab.stimuli.pipeline.build_lock import being_built
from pydantic import ValidationError
from sqlalchemy import func, select
from sqlalchemy.exc import IntegrityError, SQLAlchemyError
from sqlalchemy.orm import Session, sessionmaker

log = logging.getLogger("perceptlab")


@dataclass(frozen=True)
class Served:
    loaded: LoadedDesign
    version_id: int
    version_number: int  # the page config names it (PageConfig.version, /api/e/{slug}/config)
    clips: VersionedClips  # the clips of every stored version of this experiment
    identity: str = ""  # the version's design text and clip digests (`pins.identity`)
    experiment_id: int = 0  # its experiment's row (a version's never changes)

    @property
    def design(self) -> Design:
        return self.loaded.design


class Registry:
    def __init__(self, sessions: sessionmaker[Session]) -> None:
        self._sessions = sessions
        self._served: dict[str, Served] = {}
        self._designs: dict[int, Design] = {}
        # One hash-caching library per experiment and folder: a reload rehashes no clip.
        self._folders: dict[tuple[str, Path], ClipLibrary] = {}
        self._reloading = threading.Lock()
        self.folder: Path | None = None
        self.problems: list[str] = []
        # Designs whose clip folder a build holds (`build_lock.py`): what they served before, if
        # anything, is served until a reload after the build (the watcher's next tick).
        self.deferred: list[str] = []
        self._quiet = False  # the first load of a caller that lists the problems itself

    def load_folder(self, folder: Path, *, log_problems: bool = True) -> None:
        """Serve every valid design in `folder`; remember the problems of the others (and log
        them, unless the caller shows them itself: `perceptlab serve` lists them after the URLs)."""
        self.folder = folder
        self._quiet = not log_problems
        self.reload()
        self._quiet = False  # later reloads (edits, new clips) log what changed

    def reload(self) -> list[str]:
        """Read the folder again; serve what changed. The slugs given a new version to serve."""
        if self.folder is None:
            return []
        with self._reloading:  # the watcher and the dashboard may ask at once
            changed, problems, deferred = [], [], []
            for path in sorted(self.folder.glob("*.yaml")):
                try:
                    loaded = load_design(path)
                except DesignError as error:
                    problems.append(_summary(path, error))
                    continue
                if being_built(loaded.clip_dir):  # between its renders and its padding
                    deferred.append(f"{path}: clips being built in {loaded.clip_dir}")
                    continue
                current = self._served.get(loaded.design.slug)
                if current is None or current.identity != self._identity(loaded):
                    served = self.add(loaded)
                    changed.append(served.design.slug)
                    log.info("serving %s version %d", served.design.slug, served.version_number)
            gone = self._gone_clips()
            if problems + gone != self.problems and not self._quiet:
                for problem in problems:
                    log.error("design not served: %s", problem)
                for line in gone:
                    log.error("%s", line)
            self.problems = problems + gone
            if deferred != self.deferred:
                for line in deferred:
                    log.info("%s: read again once the build ends", line)
            self.deferred = deferred
            return changed

    def watched(self) -> list[Path]:
        """The folders whose changes can change what is served that exist now."""
        return [folder for folder in self.wanted() if folder.is_dir()]

    def wanted(self) -> list[Path]:
        """The folders whose changes can change what is served: the designs', their clips' and
        every folder a version's pinned clips are in, whether they exist yet or not."""
        folders = {self.folder} if self.folder else set()
        for served in self._served.values():
            folders |= {served.loaded.clip_dir, *served.clips.folders()}
        if self.folder is not None:
            for path in self.folder.glob("*.yaml"):
                try:  # a design not served yet (its clips missing) names its clip folder too
                    folders.add(load_design(path, check_files=False).clip_dir)
                except DesignError:
                    continue
        return sorted(folders)

    def add(self, loaded: LoadedDesign) -> Served:
        slug = loaded.design.slug
        digests = pin(self._folder(slug, loaded.clip_dir), design_files(loaded.design))
        version_id, number, experiment_id = self._record(loaded, digests)
        keep(self._folder(slug, loaded.clip_dir), digests)  # a rebuild leaves these bytes
        clips = VersionedClips(
            self._folder(slug, loaded.clip_dir),
            lambda folder: self._folder(slug, folder),
            lambda: self._stored_pins(slug),
        )
        with self._sessions() as session:
            stored = stored_designs(session, slug)
        for design in [loaded.design, *stored]:
            clips.add(design_files(design))
        for pins in self._stored_pins(slug):
            clips.pin(pins)
        served = Served(
            loaded, version_id, number, clips, identity(loaded.sha256, digests), experiment_id
        )
        self._served[loaded.design.slug] = served
        self._designs[version_id] = loaded.design
        return served

    def get(self, slug: str) -> Served | None:
        return self._served.get(slug)

    def clips(self, slug: str) -> VersionedClips | None:
        """The clips an experiment serves (None if it is not served)."""
        served = self._served.get(slug)
        return served.clips if served else None

    def slugs(self) -> list[str]:
        return sorted(self._served)

    def design_of(self, version_id: int, session: Session) -> Design:
        """The design of any stored version (an old one is read back from the database)."""
        if version_id not in self._designs:
            version = session.get(ExperimentVersion, version_id)
            self._designs[version_id] = Design.model_validate(version.design)
        return self._designs[version_id]

    def _record(self, loaded: LoadedDesign, digests: dict[str, str]) -> tuple[int, int, int]:
        for _attempt in range(3):  # another worker may record the same version at the same time
            try:
                with self._sessions() as session, session.begin():
                    return _find_or_create_version(session, loaded, digests)
            except IntegrityError:
                continue
        raise RuntimeError(f"could not record a version of {loaded.design.slug}")

    def _folder(self, slug: str, folder: Path) -> ClipLibrary:
        known = self._folders.get((slug, folder))  # a folder given resolved: no resolve again
        if known is not None:
            return known
        key = (slug, folder.resolve())
        if key not in self._folders:
            self._folders[key] = ClipLibrary(folder)
        return self._folders[key]

    def _identity(self, loaded: LoadedDesign) -> str:
        folder = self._folder(loaded.design.slug, loaded.clip_dir)
        return identity(loaded.sha256, pin(folder, design_files(loaded.design)))

    def _stored_pins(self, slug: str) -> list[Pins]:
        """Every stored version's pins (none while the database is away: asked again later)."""
        try:
            with self._sessions() as session:
                return stored_pins(session, slug)
        except SQLAlchemyError as error:
            log.warning("the clips of %s's versions not read: %s", slug, error)
            return []

    def _gone_clips(self) -> list[str]:
        """A line for each version whose pinned clips are gone: the served one (it takes no
        newcomers) and any other that has participants (it can serve them no more)."""
        lines = []
        with self._sessions() as session:
            taken = set(session.scalars(select(Participant.version_id).distinct()))
        for slug in sorted(self._served):
            served = self._served[slug]
            for pins in served.clips.pinned():
                gone = served.clips.gone(pins.version_id)
                if not gone or (
                    pins.version_id != served.version_id and pins.version_id not in taken
                ):
                    continue
                what = (
                    "it takes no newcomers"
                    if pins.version_id == served.version_id
                    else "its sessions are no longer served them"
                )
                lines.append(
                    f"{slug} version {pins.number}: {len(gone)} of its clips are no longer in "
                    f"{pins.folder} or any other clip folder of its versions (first: {gone[0]}), "
                    f"so {what}; put the files back, or build the clips again and reload"
                )
        return lines


def stored_designs(session: Session, slug: str) -> list[Design]:
    """The designs of an experiment's stored versions (its participants may be on any)."""
    stored = session.scalars(
        select(ExperimentVersion.design)
        .join(Experiment, ExperimentVersion.experiment_id == Experiment.id)
        .where(Experiment.slug == slug)
    ).all()
    designs = []
    for data in stored:
        try:
            designs.append(Design.model_validate(data))
        except ValidationError as error:  # written by an older perceptlab: skip its clips
            log.warning("a stored version of %s is not readable: %s", slug, error)
    return designs


def _summary(path: Path, error: DesignError) -> str:
    """One line per design that is not served: its first problem, and how many there are."""
    first, count = str(error.problems[0]), len(error.problems)
    if all("clip file not found" in problem.message for problem in error.problems):
        # Clips not built yet: the usual case on a fresh checkout, said in one short line.
        clips = "1 clip" if count == 1 else f"{count} clips"
        build = f"perceptlab stimuli build {path}"
        return f"{path}: {clips} not built (clip file not found); build with: {build}"
    return first if count == 1 else f"{first} (and {count - 1} more problems)"


def _find_or_create_version(
    session: Session, loaded: LoadedDesign, digests: dict[str, str]
) -> tuple[int, int, int]:
    slug = loaded.design.slug
    experiment = session.scalar(select(Experiment).where(Experiment.slug == slug))
    if experiment is None:
        experiment = Experiment(slug=slug)
        session.add(experiment)
        session.flush()
    sha = identity(loaded.sha256, digests)
    of_experiment = select(ExperimentVersion).where(
        ExperimentVersion.experiment_id == experiment.id
    )
    version = session.scalar(of_experiment.where(ExperimentVersion.sha256 == sha))
    legacy = of_experiment.where(
        ExperimentVersion.sha256 == loaded.sha256, ExperimentVersion.clip_pins.is_(None)
    )
    if version is None and (version := session.scalar(legacy)) is not None:
        # Recorded before clips were pinned (by its text alone): pinned now, as it is served.
        version.sha256, version.clip_pins = sha, digests
        version.clip_dir = str(loaded.clip_dir)
    if version is None:
        latest = session.scalar(
            select(func.max(ExperimentVersion.number)).where(
                ExperimentVersion.experiment_id == experiment.id
            )
        )
        version = ExperimentVersion(
            experiment_id=experiment.id,
            number=(latest or 0) + 1,
            sha256=sha,
            title=loaded.design.title,
            text=loaded.text,
            design=loaded.design.model_dump(mode="json"),
            clip_dir=str(loaded.clip_dir),
            clip_pins=digests,
        )
        session.add(version)
        session.flush()
    return version.id, version.number, experiment.id
