"""Build the clips a design names, incrementally, and write their manifest.

A design lists its stimuli as :class:`ClipSpec` rows; :func:`build_clips` renders each one with the
model named by ``make["model"]`` through :func:`~.clip_file.render_clip` (the one function
that writes clips, also used to render clips on demand), writes the clip, its curve CSV beside it
(same stem, ``.csv``) and ``manifest.csv`` in ``out_dir``. ``make.model: external`` marks a video
of your own (:data:`EXTERNAL`): it is checked and listed, never rendered or overwritten. Once
every clip is rendered, the clips it renders are padded to one size (:mod:`~.padding`), so that
their sizes tell no level apart (``pad`` may name fewer: clips that are also rendered one at a
time on demand are left as :func:`render_clip` writes them); the manifest records the padded
files' sha256. While it writes, the build holds the folder's lock (:mod:`~.build_lock`), so that a
server watching the folder waits for the padded clips.

Manifest columns: ``stimulus, file, curve, fps, frames, sha256, spec_hash``, then one column per
factor (union over the specs, in first-seen order). ``spec_hash`` covers the spec, the render
parameters and the source of the ``stimuli`` package and its data files (nothing outside it), so
a code or data change re-renders; a clip is skipped only when its ``spec_hash`` matches, its
file still has the recorded sha256 and its curve CSV exists. Unknown models and ``make`` keys are
rejected before anything is rendered.

Examples
--------
>>> import tempfile, pathlib
>>> out = pathlib.Path(tempfile.mkdtemp())
>>> specs = [ClipSpec("s1", "s1.mp4", {"profile": "model"}, {})]
>>> build_clips(specs, out, progress=False).name
'manifest.csv'
"""

from __future__ import annotations

import csv
import hashlib
import json
import os
import sys
from collections.abc import Collection, Mapping, Sequence
from dataclasses import dataclass
from functools import lru_cache
from importlib import resources
from pathlib import Path

from perceptlab.stimuli.pipeline.build_lock import building
from perceptlab.stimuli.pipeline.clip import check_keys
from perceptlab.stimuli.pipeline.clip_file import (
    EXTERNAL,
    curve_path,
    model_keys,
    models,
    render_clip,
)
from perceptlab.stimuli.pipeline.padding import pad_all
from perceptlab.stimuli.pipeline.video import CODECS
from perceptlab.stimuli.pipeline.workers import default_jobs, run_tasks

FIXED_COLUMNS = ("stimulus", "file", "curve", "fps", "frames", "sha256", "spec_hash")

__all__ = [
    "EXTERNAL",
    "ClipSpec",
    "build_clips",
    "curve_path",
    "file_sha256",
    "read_manifest",
    "render_clip",
]


@dataclass(frozen=True)
class ClipSpec:
    """One clip to build.

    Attributes
    ----------
    stimulus : str
        Stimulus id.
    file : str
        Clip path relative to ``out_dir``, e.g. ``"blink-SL-09-c1-e1.mp4"``; ``.mp4`` → H.264,
        ``.webm`` → VP9.
    levels : Mapping[str, str]
        Factor → level.
    make : Mapping[str, str | int | float]
        Generator parameters; empty or ``{"model": "placeholder"}`` gives a placeholder clip.
    """

    stimulus: str
    file: str
    levels: Mapping[str, str]
    make: Mapping[str, str | int | float]


@lru_cache(maxsize=1)
def _code_hash() -> str:
    """Hash of the package's source and data, so changing a model re-renders its clips."""
    root = Path(str(resources.files("perceptlab.stimuli")))
    digest = hashlib.sha256()
    for path in sorted([*root.rglob("*.py"), *root.glob("data/**/*")]):
        name = path.relative_to(root).as_posix()
        # this module only orders the work, and every build pads the clips again; clips
        # rendered already are not in the package
        skipped = ("pipeline/build.py", "pipeline/padding.py")
        if path.is_file() and name not in skipped and not name.startswith("clips/"):
            digest.update(name.encode())
            digest.update(path.read_bytes())
    return digest.hexdigest()


def spec_hash(spec: ClipSpec, fps: int, width: int, height: int) -> str:
    """Hash of everything that determines a clip's bytes."""
    payload = {
        "stimulus": spec.stimulus,
        "file": spec.file,
        "levels": dict(spec.levels),
        "make": dict(spec.make),
        "fps": fps,
        "width": width,
        "height": height,
        "code": _code_hash(),
    }
    return hashlib.sha256(json.dumps(payload, sort_keys=True, default=str).encode()).hexdigest()


def file_sha256(path: Path) -> str:
    """sha256 of a file's bytes."""
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def _validate(specs: Sequence[ClipSpec], fps: int, width: int, height: int) -> list[str]:
    """Check specs and render parameters; return the factor names in first-seen order."""
    if fps < 1:
        raise ValueError(f"fps: must be >= 1, got {fps}")
    for name, value in (("width", width), ("height", height)):
        if value < 16 or value % 2:
            raise ValueError(f"{name}: must be even and >= 16, got {value}")
    known = models()
    seen_ids: set[str] = set()
    seen_files: set[str] = set()
    factors: list[str] = []
    for spec in specs:
        where = f"stimulus {spec.stimulus!r}"
        if spec.stimulus in seen_ids:
            raise ValueError(f"{where}: duplicate stimulus id")
        seen_ids.add(spec.stimulus)
        rel = Path(spec.file)
        if rel.is_absolute() or ".." in rel.parts or rel.suffix.lower() not in CODECS:
            raise ValueError(f"{where}: file {spec.file!r} must be a relative .mp4/.webm path")
        for taken in (rel.as_posix(), curve_path(spec.file)):
            if taken in seen_files:
                raise ValueError(f"{where}: file {spec.file!r} collides with another clip")
            seen_files.add(taken)
        model = str(spec.make.get("model", "placeholder"))
        if model not in known:
            raise ValueError(
                f"{where}: unknown make key 'model' value {model!r}; choose one of {sorted(known)}"
            )
        check_keys(spec.stimulus, spec.make, model_keys(model))
        for factor in spec.levels:
            if factor in FIXED_COLUMNS:
                raise ValueError(f"{where}: factor name {factor!r} clashes with a manifest column")
            if factor not in factors:
                factors.append(factor)
    return factors


def read_manifest(path: Path) -> dict[str, dict[str, str]]:
    """A build's ``manifest.csv`` as rows by stimulus, in file order (empty if there is none)."""
    if not path.exists():
        return {}
    with path.open(newline="") as fh:
        return {row["stimulus"]: row for row in csv.DictReader(fh) if row.get("stimulus")}


def _is_current(row: dict[str, str] | None, digest: str, out_dir: Path, spec: ClipSpec) -> bool:
    if spec.make.get("model") == EXTERNAL:
        return False  # checked again on every build: cheap, and the file is the user's
    if row is None or row.get("spec_hash") != digest or row.get("file") != spec.file:
        return False
    clip, curve = out_dir / spec.file, out_dir / curve_path(spec.file)
    return clip.is_file() and curve.is_file() and file_sha256(clip) == row.get("sha256")


def _record_external(spec: ClipSpec, out_dir: Path, digest: str) -> dict[str, str]:
    import imageio_ffmpeg

    target = out_dir / spec.file
    if not target.is_file():
        raise ValueError(
            f"stimulus {spec.stimulus!r}: make key 'model' is {EXTERNAL!r}, so {spec.file!r} must "
            f"be your own video in {out_dir}; it is not there"
        )
    frames, secs = imageio_ffmpeg.count_frames_and_secs(str(target))
    return {
        "stimulus": spec.stimulus,
        "file": spec.file,
        "curve": "",
        "fps": f"{frames / secs:.3f}" if secs else "",
        "frames": str(frames),
        "sha256": file_sha256(target),
        "spec_hash": digest,
    }


def _render(
    spec: ClipSpec, out_dir: Path, fps: int, width: int, height: int, digest: str
) -> dict[str, str]:
    if spec.make.get("model") == EXTERNAL:
        return _record_external(spec, out_dir, digest)
    done = render_clip(
        spec.make, out_dir / spec.file, fps=fps, width=width, height=height, stimulus=spec.stimulus
    )
    return {
        "stimulus": spec.stimulus,
        "file": spec.file,
        "curve": curve_path(spec.file),
        "fps": str(fps),
        "frames": str(done.frames),
        "sha256": done.sha256,
        "spec_hash": digest,
    }


def _write_manifest(path: Path, rows: list[dict[str, str]], factors: list[str]) -> None:
    tmp = path.with_name(f".{path.name}.tmp{os.getpid()}")
    with tmp.open("w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=[*FIXED_COLUMNS, *factors], extrasaction="ignore")
        writer.writeheader()
        writer.writerows(rows)
    os.replace(tmp, path)


class _Progress:
    """Build progress on stderr: a tqdm bar on a terminal, else a line per tenth of the clips.

    A redrawn bar in a file (a CI log) would be hundreds of carriage-return updates on one line,
    so when stderr is not a terminal at most eleven plain lines are written.
    """

    def __init__(self, total: int, skipped: int) -> None:
        self.total, self.done, self.rendered = total, skipped, 0
        self.bar = None
        self.next_line = 0
        if sys.stderr.isatty():
            from tqdm import tqdm

            self.bar = tqdm(total=total, initial=skipped, desc="clips", unit="clip", leave=True)
        self._line()

    def _line(self) -> None:
        if self.bar is None and (self.done >= self.next_line or self.done == self.total):
            print(
                f"clips: {self.done}/{self.total} ({self.rendered} rendered)",
                file=sys.stderr,
                flush=True,
            )
            self.next_line = self.done + max(1, -(-self.total // 10))

    def step(self) -> None:
        """One more clip rendered."""
        self.done += 1
        self.rendered += 1
        if self.bar is not None:
            self.bar.update(1)
            self.bar.set_postfix(rendered=self.rendered)
        self._line()

    def close(self) -> None:
        """End the bar (on a terminal; the plain lines end by themselves)."""
        if self.bar is not None:
            self.bar.close()


def build_clips(
    specs: Sequence[ClipSpec],
    out_dir: Path,
    *,
    fps: int = 30,
    width: int = 320,
    height: int = 240,
    progress: bool = True,
    jobs: int | None = None,
    pad: Collection[str] | None = None,
) -> Path:
    """Render every clip of ``specs`` into ``out_dir`` and write ``manifest.csv``.

    Parameters
    ----------
    specs : Sequence[ClipSpec]
        The clips; ids and files must be unique.
    out_dir : pathlib.Path
        Destination folder (created if missing).
    fps, width, height : int
        Render parameters shared by all clips (width and height even).
    progress : bool
        Report progress on stderr: a bar on a terminal, at most eleven lines otherwise.
    jobs : int, optional
        Worker processes rendering clips at once (default: every core this process may use,
        :func:`~.workers.default_jobs`); 1 renders in this process, one clip after the other.
        The clips' bytes are the same whatever the number.
    pad : Collection[str], optional
        The files padded to one size once all are rendered (default: every clip rendered;
        videos of your own are never padded).

    Returns
    -------
    pathlib.Path
        The manifest path, ``out_dir / "manifest.csv"``.

    Raises
    ------
    ValueError
        Naming the stimulus and the ``make`` key for unknown models or parameters, or the field
        for bad render parameters, duplicate ids or colliding files.
    RuntimeError
        Naming the stimulus whose rendering failed, or the ones being rendered when a worker
        process died (:mod:`~.workers`).

    Notes
    -----
    Clips are rendered on a pool of processes (:mod:`~.workers`): drawing frames is numpy code
    that holds the GIL. When a clip fails the others are still rendered, and the manifest is
    written whatever happens, so the clips already rendered are not rendered again.
    """
    out_dir = Path(out_dir)
    factors = _validate(specs, fps, width, height)
    jobs = default_jobs() if jobs is None else jobs
    if jobs < 1:
        raise ValueError(f"jobs: must be >= 1, got {jobs}")
    with building(out_dir):  # a server watching the folder waits for the padded clips
        return _build(specs, out_dir, factors, fps, width, height, progress, jobs, pad)


def _build(
    specs: Sequence[ClipSpec],
    out_dir: Path,
    factors: list[str],
    fps: int,
    width: int,
    height: int,
    progress: bool,
    jobs: int,
    pad: Collection[str] | None,
) -> Path:
    manifest = out_dir / "manifest.csv"
    old = read_manifest(manifest)
    rows: dict[str, dict[str, str]] = {}
    todo: list[tuple[ClipSpec, str]] = []
    for spec in specs:
        digest = spec_hash(spec, fps, width, height)
        row = old.get(spec.stimulus)
        if _is_current(row, digest, out_dir, spec):
            rows[spec.stimulus] = dict(row)  # type: ignore[arg-type]
        else:
            todo.append((spec, digest))
    try:
        _render_all(todo, rows, out_dir, fps, width, height, len(specs), progress, jobs)
        _pad([s for s in specs if pad is None or s.file in pad], rows, out_dir)
    finally:
        ordered = []
        for spec in specs:
            if spec.stimulus in rows:
                ordered.append(
                    {**rows[spec.stimulus], **{f: spec.levels.get(f, "") for f in factors}}
                )
        _write_manifest(manifest, ordered, factors)
    return manifest


def _pad(specs: Sequence[ClipSpec], rows: dict[str, dict[str, str]], out_dir: Path) -> None:
    """Pad the rendered clips to one size (your own videos are left as they are) and record
    the sha256 of each clip rewritten."""
    rendered = {
        out_dir / spec.file: spec.stimulus
        for spec in specs
        if spec.make.get("model") != EXTERNAL and spec.stimulus in rows
    }
    for path in pad_all(rendered):
        rows[rendered[path]]["sha256"] = file_sha256(path)


def _affinity(spec: ClipSpec) -> str:
    """Clips that share a model, character and renderer share built meshes and drawn states,
    so a worker keeps to one such group (:mod:`~.workers`)."""
    return "/".join(str(spec.make.get(k, "")) for k in ("model", "character", "render"))


def _render_all(
    todo: list[tuple[ClipSpec, str]],
    rows: dict[str, dict[str, str]],
    out_dir: Path,
    fps: int,
    width: int,
    height: int,
    total: int,
    progress: bool,
    jobs: int,
) -> None:
    bar = _Progress(total, total - len(todo)) if progress else None

    def done(row: dict[str, str]) -> None:
        rows[row["stimulus"]] = row
        if bar is not None:
            bar.step()

    try:
        tasks = [(s.stimulus, _affinity(s), (s, out_dir, fps, width, height, d)) for s, d in todo]
        run_tasks(tasks, _render, jobs=jobs, on_result=done)
    finally:
        if bar is not None:
            bar.close()
