"""Render one clip file and its curve CSV from a ``make``, atomically: what every build writes.

:func:`render_clip` is the one place a clip is rendered to disk: :func:`~.build.build_clips` calls
it for every clip it renders, and a server rendering clips on demand calls it too, so a clip
rendered either way has the same bytes (for the same ``make``, fps and size) up to the padding
a build appends.

Notes
-----
- **Atomic.** The curve CSV and then the clip are written under temporary names in the target's
  folder (this process's id and a random part in them) and moved into place with
  :func:`os.replace`. A reader sees no file or the whole file, never part of one; two processes
  rendering the same clip at once each write their own temporary files and the last rename
  wins, with the same bytes. The clip is renamed last, so when it exists its curve CSV does.
- **Only the make.** The bytes depend on ``make``, fps, width and height alone (a build then
  pads its clips to one size, :mod:`~.padding`). The stimulus id
  only names the clip in error messages. The placeholder, whose colours tell clips apart, is
  tinted by the clip file's stem (``s1.mp4`` → ``"s1"``), which the clip's path already gives.

Examples
--------
>>> import tempfile, pathlib
>>> out = pathlib.Path(tempfile.mkdtemp()) / "b.mp4"
>>> done = render_clip({"model": "blink", "duration_frames": 7.5}, out, fps=30, width=64,
...                    height=48)
>>> done.path.name, done.curve.name, done.frames
('b.mp4', 'b.csv', 36)
"""

from __future__ import annotations

import hashlib
import os
import secrets
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path

from perceptlab.stimuli.pipeline.clip import Clip, check_keys, write_curve_csv
from perceptlab.stimuli.pipeline.placeholder import render_placeholder
from perceptlab.stimuli.pipeline.video import CODECS, encode

Model = Callable[..., Clip]

EXTERNAL = "external"
"""``make.model: external``: the clip is a video of your own, already in ``out_dir``; the build
checks it is there and records it in the manifest (frames counted, sha256), and never writes it."""


def _external(*_args: object, **_kwargs: object) -> Clip:
    raise AssertionError("external clips are not rendered")  # render_clip refuses them first


def models() -> dict[str, Model]:
    """Model name (``make["model"]``) → renderer, the placeholder and ``external`` included."""
    found: dict[str, Model] = {"placeholder": render_placeholder, EXTERNAL: _external}
    from perceptlab.stimuli.pipeline.render import MODELS

    found.update(MODELS)
    return found


def model_keys(model: str) -> set[str]:
    """The ``make`` keys ``model`` accepts."""
    from perceptlab.stimuli.pipeline.render import KEYS

    return KEYS.get(model, {"model"})


def curve_path(file: str) -> str:
    """The curve CSV of clip ``file`` (same folder and stem)."""
    return Path(file).with_suffix(".csv").as_posix()


@dataclass(frozen=True)
class Rendered:
    """A clip :func:`render_clip` wrote: its path, its curve CSV, frame count and sha256."""

    path: Path
    curve: Path
    frames: int
    sha256: str


def render_clip(
    make: Mapping[str, object],
    out_path: Path,
    *,
    fps: int,
    width: int,
    height: int,
    stimulus: str | None = None,
) -> Rendered:
    """Render the clip of ``make`` to ``out_path`` and its curve CSV beside it (``.csv``).

    Parameters
    ----------
    make : Mapping[str, object]
        Generator parameters, as a design's ``make`` (``model`` chooses the model, keys in
        :mod:`~.render`); empty or ``{"model": "placeholder"}`` gives a placeholder clip.
    out_path : pathlib.Path
        The clip; ``.mp4`` → H.264, ``.webm`` → VP9. Its folder is created if missing.
    fps, width, height : int
        Frame rate and size (even width and height).
    stimulus : str, optional
        The name errors give the clip (default: the file's name); it does not change the bytes.

    Returns
    -------
    Rendered
        The paths written, the number of frames and the clip's sha256.

    Raises
    ------
    ValueError
        Naming the stimulus and the ``make`` key for an unknown model or key or a bad value
        (``external`` clips are not rendered), or the suffix.
    RuntimeError
        If the encoder fails. No file is left under either name, nor a temporary one.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> folder = pathlib.Path(tempfile.mkdtemp())
    >>> a = render_clip({}, folder / "one" / "x.mp4", fps=30, width=32, height=32)
    >>> b = render_clip({}, folder / "two" / "x.mp4", fps=30, width=32, height=32, stimulus="s")
    >>> a.sha256 == b.sha256
    True
    """
    out_path = Path(out_path)
    name = stimulus if stimulus is not None else out_path.name
    suffix = out_path.suffix.lower()
    if suffix not in CODECS:
        raise ValueError(f"stimulus {name!r}: file {out_path.name!r} must end in .mp4 or .webm")
    found = models()
    model = str(make.get("model", "placeholder"))
    if model not in found or model == EXTERNAL:
        choices = sorted(set(found) - {EXTERNAL})
        raise ValueError(
            f"stimulus {name!r}: make key 'model' value {model!r} cannot be rendered; "
            f"choose one of {choices}"
        )
    check_keys(name, make, model_keys(model))
    extra = {"tint": out_path.stem} if model == "placeholder" else {}
    clip = found[model](name, dict(make), fps=fps, width=width, height=height, **extra)
    out_path.parent.mkdir(parents=True, exist_ok=True)
    part = f"{os.getpid()}-{secrets.token_hex(4)}"
    tmp_clip = out_path.with_name(f".{out_path.stem}.{part}{suffix}")
    curve = out_path.with_suffix(".csv")
    tmp_curve = out_path.with_name(f".{out_path.stem}.{part}.csv")
    try:
        write_curve_csv(tmp_curve, clip.curve, fps)
        encode(clip.frames, tmp_clip, fps=fps)
        digest = hashlib.sha256(tmp_clip.read_bytes()).hexdigest()
        os.replace(tmp_curve, curve)
        os.replace(tmp_clip, out_path)
    finally:  # interrupted or failed: leave no temporary file behind
        tmp_curve.unlink(missing_ok=True)
        tmp_clip.unlink(missing_ok=True)
    return Rendered(out_path, curve, len(clip.frames), digest)
