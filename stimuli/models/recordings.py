"""Read eyelid and smile recordings (CSV, optionally gzipped) and fit the default models on them.

The formats are documented in ``stimuli/README.md`` ("Your own recordings"). Lines starting with
``#`` are comments. By default the SYNTHETIC files in ``stimuli/data/`` are used; point
:func:`blink_data` / :func:`smile_data` at your own files to fit the models on real recordings.

Examples
--------
>>> model, real = blink_data()
>>> model.fps, len(real) > 10
(300.0, True)
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np
import pandas as pd
from perceptlab.stimuli.models.blinks import closure, find_blinks
from perceptlab.stimuli.models.pca_profile import PCAProfileModel
from perceptlab.stimuli.models.synthetic import EYELID_FILE, SMILE_FILE

EYELID_COLUMNS = ("recording", "fps", "frame", "distance")
SMILE_COLUMNS = ("smile", "actor", "smile_type", "fps", "frame", "vertex", "x", "y", "z")


def _read(path: Path, columns: tuple[str, ...]) -> pd.DataFrame:
    frame = pd.read_csv(path, comment="#")
    missing = [c for c in columns if c not in frame.columns]
    if missing:
        raise ValueError(f"{missing[0]}: column missing from {path}")
    return frame


def read_eyelid_csv(path: Path = EYELID_FILE) -> dict[str, tuple[float, np.ndarray]]:
    """``{recording: (fps, distance per frame)}`` from an eyelid CSV."""
    frame = _read(Path(path), EYELID_COLUMNS)
    out = {}
    for name, group in frame.groupby("recording", sort=False):
        group = group.sort_values("frame")
        out[str(name)] = (float(group["fps"].iloc[0]), group["distance"].to_numpy(float))
    return out


@dataclass(frozen=True)
class SmileRecording:
    """One recorded smile: vertex trajectories (frames × vertices × 3, mm) and its labels."""

    smile: str
    actor: str
    smile_type: str
    fps: float
    vertex_names: tuple[str, ...]
    vertices: np.ndarray


def read_smile_csv(path: Path = SMILE_FILE) -> list[SmileRecording]:
    """Smiles from a long-format smile CSV (one row per smile × frame × vertex)."""
    frame = _read(Path(path), SMILE_COLUMNS)
    out = []
    for sid, group in frame.groupby("smile", sort=False):
        names = tuple(dict.fromkeys(group["vertex"].astype(str)))
        table = group.pivot_table(index="frame", columns="vertex", values=["x", "y", "z"])
        vertices = np.stack([table[axis][list(names)].to_numpy(float) for axis in "xyz"], axis=-1)
        out.append(
            SmileRecording(
                str(sid),
                str(group["actor"].iloc[0]),
                str(group["smile_type"].iloc[0]),
                float(group["fps"].iloc[0]),
                names,
                vertices,
            )
        )
    return out


@lru_cache(maxsize=4)
def blink_data(path: Path = EYELID_FILE) -> tuple[PCAProfileModel, tuple[np.ndarray, ...]]:
    """Segment every recording, fit the blink model on NC closures; return it and the closures.

    All recordings must share one frame rate (the model's). The closures (0 open … 1 closed,
    naturally closed) are the "real" profiles of Ch2 Exp1.
    """
    recordings = read_eyelid_csv(path)
    rates = {fps for fps, _ in recordings.values()}
    if len(rates) != 1:
        raise ValueError(f"fps: eyelid recordings must share one frame rate, got {sorted(rates)}")
    closures = []
    for _, distance in recordings.values():
        closures += [closure(distance, b, "NC") for b in find_blinks(distance)]
    model = PCAProfileModel.fit(closures, fps=rates.pop(), valid=(0.0, 1.0), tolerance=0.03)
    return model, tuple(closures)


@lru_cache(maxsize=4)
def smile_data(path: Path = SMILE_FILE) -> tuple[SmileRecording, ...]:
    """All smiles of a smile CSV (cached)."""
    return tuple(read_smile_csv(path))
