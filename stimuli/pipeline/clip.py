"""A rendered clip in memory (frames and per-frame curves) and its curve CSV.

The curve CSV is the animation-curve export of a clip: one row per video frame, columns
``frame`` (0-based), ``time_ms``, then one column per channel — ``blink`` (0 = open … 1 = closed),
``smile`` (0 = neutral … 1 = peak), ``head_pitch_deg`` and any model-specific extras (e.g.
``lower_lid_dy``). Values are written with 6 decimals, enough for keyframe import into Maya or
Blender.

Examples
--------
>>> import numpy as np
>>> curve = standard_curve(30, blink=np.array([0.0, 1.0, 0.0]))
>>> list(curve)
['blink', 'smile', 'head_pitch_deg']
"""

from __future__ import annotations

import csv
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

STANDARD_CHANNELS = ("blink", "smile", "head_pitch_deg")


@dataclass
class Clip:
    """Frames (n × h × w × 3 uint8) and the channels that drove them (name → length-n array)."""

    frames: np.ndarray
    curve: dict[str, np.ndarray] = field(default_factory=dict)


def standard_curve(fps: int, **channels: np.ndarray) -> dict[str, np.ndarray]:
    """Fill the standard channels (missing ones are zeros) and keep extras after them.

    Raises
    ------
    ValueError
        Naming the channel if the lengths differ or no channel is given.
    """
    del fps  # the frame rate only matters when writing time_ms
    if not channels:
        raise ValueError("channels: at least one channel is needed")
    n = len(next(iter(channels.values())))
    out: dict[str, np.ndarray] = {}
    for name in (*STANDARD_CHANNELS, *[c for c in channels if c not in STANDARD_CHANNELS]):
        values = np.asarray(channels.get(name, np.zeros(n)), dtype=float)
        if len(values) != n:
            raise ValueError(f"{name}: has {len(values)} frames, expected {n}")
        out[name] = values
    return out


def write_curve_csv(path: Path, curve: Mapping[str, np.ndarray], fps: int) -> Path:
    """Write ``curve`` as the per-frame CSV described in the module docstring."""
    names = list(curve)
    n = len(curve[names[0]]) if names else 0
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w", newline="") as fh:
        writer = csv.writer(fh)
        writer.writerow(["frame", "time_ms", *names])
        for i in range(n):
            row = [f"{float(curve[c][i]):.6f}" for c in names]
            writer.writerow([i, f"{1000.0 * i / fps:.3f}", *row])
    return path


def read_curve_csv(path: Path) -> dict[str, np.ndarray]:
    """Read a curve CSV back into ``{channel: values}`` (``frame`` and ``time_ms`` included)."""
    with Path(path).open(newline="") as fh:
        rows = list(csv.DictReader(fh))
    if not rows:
        return {}
    return {k: np.array([float(r[k]) for r in rows]) for k in rows[0]}


def check_keys(stimulus: str, make: Mapping[str, object], allowed: Iterable[str]) -> None:
    """Raise ``ValueError`` naming the stimulus and the first ``make`` key not in ``allowed``."""
    allowed = set(allowed)
    for key in make:
        if key not in allowed:
            raise ValueError(
                f"stimulus {stimulus!r}: unknown make key {key!r} for model "
                f"{make.get('model', 'placeholder')!r}; allowed: {sorted(allowed)}"
            )
