"""SYNTHETIC recordings so the models fit out of the box (the thesis's recordings are not public).

Run ``python -m perceptlab.stimuli.models.synthetic`` to regenerate ``stimuli/data/``; the output is
deterministic (fixed seeds). Every file starts with ``# SYNTHETIC`` comment lines saying how it
was made.

Notes
-----
Eyelid signal (``eyelid_synthetic.csv.gz``): one actor, inter-eyelid distance in pixels at
300 fps, open level 30 px with slow drift and tracking noise (SD 0.15 px), six minutes. Blinks
every 2–12 s; each closes in ~25 frames (a near-linear ease-in, ``w = u**1.3``) and opens in ~75
frames with an asymptotic, exponential approach (``w = (e^{-4u} - e^{-4}) / (1 - e^{-4})``), the
fast-closing / slow-opening shape of Ch2 Figure 2.3, about 9 frames at 30 fps (Figure 2.6). Half
the blinks close fully, the others to 80–100 % (Ch2 §2.3.1: "as many as 50 % … not reaching the
fully closed position"). The seed is one whose six minutes hold 49 blinks (8.2 per minute, Actor 1
of §2.2.2) on which the blink model keeps five components for 98 % of the variance, as §2.2.3
reports.

Smile trajectories (``smiles_synthetic.csv.gz``): seven face vertices in mm at 120 fps, 25
spontaneous and 3 posed smiles of actor SD and 3 of each of actor KB, calibrated to the thesis's
Table 3.3; the recipe is in :mod:`~perceptlab.stimuli.models.synthetic_smiles`.

Examples
--------
>>> distance, planted = eyelid_signal(np.random.default_rng(0), seconds=20)
>>> len(distance), len(planted) > 0
(6000, True)
"""

from __future__ import annotations

import gzip
from importlib import resources
from pathlib import Path

import numpy as np
from perceptlab.stimuli.models.blinks import Blink
from perceptlab.stimuli.models.synthetic_smiles import FPS as SMILE_FPS
from perceptlab.stimuli.models.synthetic_smiles import synthetic_smiles
from perceptlab.stimuli.schematic.face import SMILE_VERTICES

DATA_DIR = Path(str(resources.files("perceptlab.stimuli") / "data"))  # package data
EYELID_FILE = DATA_DIR / "eyelid_synthetic.csv.gz"
SMILE_FILE = DATA_DIR / "smiles_synthetic.csv.gz"
EYELID_FPS = 300


def blink_shape(closing: int, opening: int, amplitude: float) -> np.ndarray:
    """Closure of one planted blink: ``closing + opening + 1`` frames, apex = ``amplitude``."""
    u1 = np.linspace(0.0, 1.0, closing + 1)
    u2 = np.linspace(0.0, 1.0, opening + 1)[1:]
    down = u1**1.3
    up = (np.exp(-4 * u2) - np.exp(-4)) / (1 - np.exp(-4))
    return amplitude * np.concatenate([down, up])


def eyelid_signal(
    rng: np.random.Generator,
    seconds: float = 360.0,
    fps: int = EYELID_FPS,
    open_px: float = 30.0,
    noise_px: float = 0.15,
) -> tuple[np.ndarray, list[Blink]]:
    """A synthetic inter-eyelid distance signal and the blinks planted in it."""
    n = int(round(seconds * fps))
    t = np.arange(n) / fps
    drift = 0.8 * np.sin(2 * np.pi * t / 37.0) + 0.4 * np.sin(2 * np.pi * t / 11.0 + 1.0)
    closure = np.zeros(n)
    planted: list[Blink] = []
    start = int(rng.uniform(1.5, 4.0) * fps)
    while True:
        c = int(np.clip(rng.normal(25, 3), 17, 35))
        o = int(np.clip(rng.normal(75, 12), 45, 110))
        if start + c + o + 2 * fps >= n:
            break
        amp = 1.0 if rng.random() < 0.5 else rng.uniform(0.8, 1.0)
        closure[start : start + c + o + 1] = blink_shape(c, o, amp)
        planted.append(Blink(start, start + c, start + c + o))
        start += c + o + int(rng.uniform(2.0, 12.0) * fps)
    distance = (open_px + drift) * (1.0 - closure) + rng.normal(0, noise_px, n)
    return np.clip(distance, 0.0, None), planted


def _header(lines: list[str]) -> str:
    return "".join(
        f"# {line}\n"
        for line in [
            "SYNTHETIC DATA - not a recording of any person.",
            *lines,
            "Regenerate: python -m perceptlab.stimuli.models.synthetic",
        ]
    )


def write_eyelid(path: Path = EYELID_FILE, seed: int = 2) -> Path:
    """Write the synthetic eyelid CSV (columns ``recording, fps, frame, distance``)."""
    distance, planted = eyelid_signal(np.random.default_rng(seed))
    head = _header(
        [
            f"Inter-eyelid distance (px) of one synthetic actor at {EYELID_FPS} fps,",
            f"{len(planted)} planted blinks; see stimuli/models/synthetic.py for the recipe.",
        ]
    )
    body = "".join(f"A1,{EYELID_FPS},{i},{d:.3f}\n" for i, d in enumerate(distance))
    path.parent.mkdir(parents=True, exist_ok=True)
    with gzip.GzipFile(path, "wb", mtime=0) as fh:
        fh.write((head + "recording,fps,frame,distance\n" + body).encode())
    return path


def write_smiles(path: Path = SMILE_FILE) -> Path:
    """Write the synthetic smile CSV (one row per smile × frame × vertex)."""
    smiles = synthetic_smiles()
    rows = ["smile,actor,smile_type,fps,frame,vertex,x,y,z\n"]
    for sid, actor, kind, v in smiles:
        for f in range(len(v)):
            for j, name in enumerate(SMILE_VERTICES):
                x, y, z = v[f, j]
                rows.append(
                    f"{sid},{actor},{kind},{SMILE_FPS},{f},{name},{x:.3f},{y:.3f},{z:.3f}\n"
                )
    head = _header(
        [
            f"Vertex trajectories (mm) of {len(smiles)} synthetic smiles at {SMILE_FPS} fps,",
            "calibrated to the thesis's Table 3.3; see stimuli/models/synthetic_smiles.py.",
        ]
    )
    path.parent.mkdir(parents=True, exist_ok=True)
    with gzip.GzipFile(path, "wb", mtime=0) as fh:
        fh.write((head + "".join(rows)).encode())
    return path


def main() -> None:
    """Regenerate both synthetic data files."""
    for path in (write_eyelid(), write_smiles()):
        print(f"wrote {path} ({path.stat().st_size // 1024} KiB)")


if __name__ == "__main__":
    main()
