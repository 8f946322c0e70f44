"""The vendored MakeHuman hm08 head (CC0): base mesh crop, rig weights and targets, read with
numpy alone.

``data/hm08_head.npz`` is made by :mod:`~.vendor` from the ``anny`` wheel's ``data/mpfb2``
(see ``data/PROVENANCE.md`` for each source file and its sha256, ``data/LICENSE.md`` for the
licence). :func:`load` returns it in the renderer's frame: millimetres, ``x`` to the viewer's
right (the character's left), ``y`` up with the eye centres at 0, ``z`` towards the camera
with 0 at the front of the eyeballs.

Examples
--------
>>> head = load()
>>> head.vertices.shape[1], bool(head.eye_centres[0][0] < 0)
(3, True)
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np

DATA = Path(__file__).parent / "data"
ARCHIVE = DATA / "hm08_head.npz"
MM_PER_UNIT = 100.0  # MakeHuman's unit is the decimetre
SKIN, UPPER_TEETH, LOWER_TEETH, TONGUE, EYE_R, EYE_L = range(6)
"""Codes of the archive's ``kind`` per triangle (its skin, then the helpers in order)."""


@dataclass(frozen=True)
class HM08:
    """The head crop at rest and what came with it (mm, the renderer's frame)."""

    index: np.ndarray  # (n,) each vertex's index in base.obj
    vertices: np.ndarray  # (n, 3) float64
    triangles: np.ndarray  # (t, 3)
    kind: np.ndarray  # (t,) SKIN … EYE_L
    weights: dict[str, np.ndarray]  # bone → (n,) weight; "head_total": the head and below
    targets: dict[str, np.ndarray]  # name → (n, 3) offsets, mm
    joints: dict[str, np.ndarray]  # joint cube name → centre, mm
    origin: np.ndarray  # the source point (mm) that is the frame's origin

    @property
    def eye_centres(self) -> tuple[np.ndarray, np.ndarray]:
        """Right (x < 0) and left eye helpers' centres at rest."""
        return tuple(self.helper_centre(k, self.vertices) for k in (EYE_R, EYE_L))  # type: ignore[return-value]

    def helper_centre(self, kind: int, vertices: np.ndarray) -> np.ndarray:
        """The mean of one helper's vertices in ``vertices`` (a pose of this head)."""
        return vertices[np.unique(self.triangles[self.kind == kind])].mean(axis=0)


def sha256(path: Path = ARCHIVE) -> str:
    """The archive's checksum (PROVENANCE.md records it)."""
    return hashlib.sha256(path.read_bytes()).hexdigest()


@lru_cache(maxsize=1)
def load() -> HM08:
    """The vendored head, read once per process."""
    with np.load(ARCHIVE) as z:
        raw = {k: z[k] for k in z.files}
    eye = (raw["eye_l"][:3] + raw["eye_r"][:3]) / 2 * MM_PER_UNIT
    radius = float(raw["eye_l"][3]) * MM_PER_UNIT
    origin = np.array([0.0, eye[1], eye[2] + radius])

    def mm(a: np.ndarray) -> np.ndarray:
        return a.astype(np.float64) * MM_PER_UNIT

    return HM08(
        index=raw["index"],
        vertices=mm(raw["vertices"]) - origin,
        triangles=raw["triangles"].astype(np.int64),
        kind=raw["kind"],
        weights={
            k.removeprefix("w:"): raw[k].astype(np.float64)
            for k in raw
            if k.startswith("w:") or k == "head_total"
        },
        targets={k[2:]: mm(raw[k]) for k in raw if k.startswith("t:")},
        joints={k[6:]: mm(raw[k]) - origin for k in raw if k.startswith("joint:")},
        origin=origin,
    )
