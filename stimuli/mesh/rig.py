"""The rig: the thesis's curves moving the mesh of :mod:`~.mesh`.

Three controls, each from the same per-frame values the schematic renderer draws:

- **blink** ``w`` (0 open … 1 closed) and the lower lid's offsets ``dy, dx`` (Ch2 Exp3) set the
  eyelid grids (:func:`~.mesh_parts.lid_points`);
- **smile markers** ``V(t)``: the displacements ``D_i(t) = V_i(t) − V_i(neutral)`` of the seven
  markers (:data:`~.face.SMILE_VERTICES`, mm, 3-D) move the skin through radial basis functions
  centred on the character's anchors, like the influence spheres the thesis bound to its meshes
  (Ch3 §3.2.4): every skin vertex moves by ``Σ_i W_vi D_i(t)`` with ``W = K(v, c) K(c, c)^{-1}``
  and a Gaussian kernel ``K(a, b) = exp(−|a − b|² / σ²)``, ``σ`` = 0.95 mouth half-widths, so each
  anchor moves exactly by its marker's displacement, depth included, and the rest follows
  smoothly. Distances are measured with the two sides of the mouth pushed apart
  (``y ± 12 mm`` between the corners) so the upper lip follows ``lip_upper`` and the lower lip
  ``lip_lower``; a falloff keeps the forehead, eyes and back of the head still. The lower teeth
  follow the chin;
- **head pitch** (Ch4 §4.2.2; backward positive): the head turns by the upper-neck angle about
  :data:`UPPER_NECK`, then head and neck by the lower-neck angle about :data:`LOWER_NECK`.

Examples
--------
>>> rig = Rig.of("photoreal")
>>> v = rig.pose(markers=np.zeros((7, 3)), neutral=np.zeros((7, 3)))
>>> bool(np.allclose(v, rig.mesh.vertices))
True
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
from perceptlab.stimuli.mesh.geometry import Mesh, head_mesh
from perceptlab.stimuli.mesh.parts import lid_points
from perceptlab.stimuli.mesh.raster import vertex_normals

UPPER_NECK = np.array([0.0, -48.0, -82.0])
"""The upper-neck (atlanto-occipital) pivot, mm in head coordinates."""

LOWER_NECK = np.array([0.0, -205.0, -62.0])
"""The lower-neck pivot at the base of the neck (sternum level)."""

MOUTH_SPLIT_MM = 12.0
N_MARKERS = 7


def pitch_matrix(deg: float) -> np.ndarray:
    """Rotation for a backward pitch of ``deg`` degrees (the face turns up, the crown back)."""
    a = -np.radians(deg)
    c, s = np.cos(a), np.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


class Rig:
    """Poses one character's mesh; build with :meth:`of` (cached per character)."""

    def __init__(self, mesh: Mesh) -> None:
        self.mesh = mesh
        sh = mesh.shape
        skin = mesh.groups["skin"]
        rest = mesh.vertices
        mw = sh.mouth_half_width
        sigma = 0.95 * mw

        def mapped(idx: np.ndarray) -> np.ndarray:
            p = rest[idx].copy()
            spread = np.clip(1.0 - (p[:, 0] / mw) ** 2, 0.0, 1.0)
            p[:, 1] += mesh.side[idx] * MOUTH_SPLIT_MM * spread
            return p

        centres = mapped(mesh.anchors)
        kern = lambda a, b: np.exp(-((a[:, None] - b[None]) ** 2).sum(-1) / sigma**2)  # noqa: E731
        pts = mapped(skin)
        weights = np.linalg.solve(kern(centres, centres), kern(pts, centres).T).T
        nearest = np.sqrt(((pts[:, None] - centres[None]) ** 2).sum(-1)).min(axis=1)
        falloff = np.exp(-((nearest / (2.2 * sigma)) ** 4))
        weights *= falloff[:, None]
        moving = np.flatnonzero(np.abs(weights).max(axis=1) > 1e-4)
        self._skin_idx = skin[moving]
        self._skin_w = weights[moving]
        self._head = mesh.groups["head"]
        self._moved = np.concatenate([mesh.groups["head"], mesh.groups["neck"]])
        # Normals: at rest once; per frame only where the skin deforms or the lids move.
        self.rest_normals = vertex_normals(rest, mesh.triangles)
        lids = np.concatenate([mesh.groups[f"lid{k}{n}"] for k in (0, 1) for n in "ul"])
        self._bent = np.union1d(self._skin_idx, lids)
        bent = np.zeros(len(rest), bool)
        bent[self._bent] = True
        self._bent_tris = mesh.triangles[bent[mesh.triangles].any(axis=1)]
        self._neck = mesh.groups["neck"]
        self._jaw = mesh.groups["jaw"]
        self._lids = [
            (mesh.groups[f"lid{k}{n}"], mesh.eyes[k], n == "u") for k in (0, 1) for n in "ul"
        ]
        self.lid_vertices = np.unique(lids)
        """Every vertex :meth:`lids` moves."""

    @classmethod
    def of(cls, name: str, detail: float = 1.0) -> Rig:
        """The rig of the built-in 3-D character ``name`` (mesh ``detail`` as in build_head)."""
        return _rig(name, detail)

    def lids(self, vertices: np.ndarray, blink: float, dy: float = 0.0, dx: float = 0.0) -> None:
        """Set the four eyelids of ``vertices`` (in place) for one blink state."""
        if self.mesh.weights is not None:
            hm08_lids(self.mesh, vertices, float(blink), float(dy), float(dx))
            return
        for idx, eye, upper in self._lids:
            vertices[idx] = lid_points(eye, upper, float(blink), float(dy), float(dx)).reshape(
                -1, 3
            )

    def pose(
        self,
        *,
        blink: float = 0.0,
        lower_dy: float = 0.0,
        lower_dx: float = 0.0,
        markers: np.ndarray | None = None,
        neutral: np.ndarray | None = None,
        lower_deg: float = 0.0,
        upper_deg: float = 0.0,
    ) -> np.ndarray:
        """Vertex positions (n × 3, mm) for one frame's channel values.

        ``markers`` and ``neutral`` are 7 × 3 marker positions (mm) in
        :data:`~.face.SMILE_VERTICES` order; only their difference matters.
        """
        v = self._deform(blink, lower_dy, lower_dx, markers, neutral)
        return self._pitch(v, lower_deg, upper_deg)

    def pose_normals(self, **controls: float | np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`pose` and the vertex normals of that pose.

        Only the deforming skin and the lids get new normals; rigid parts turn their rest ones.
        """
        lower, upper = controls.pop("lower_deg", 0.0), controls.pop("upper_deg", 0.0)
        v = self._deform(
            controls.get("blink", 0.0),
            controls.get("lower_dy", 0.0),
            controls.get("lower_dx", 0.0),
            controls.get("markers"),
            controls.get("neutral"),
        )
        n = self.rest_normals.copy()
        t = self._bent_tris
        p = v[t]
        face = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
        acc = np.zeros((len(v), 3))
        for k in range(3):
            for axis in range(3):
                acc[:, axis] += np.bincount(t[:, k], face[:, axis], minlength=len(v))
        b = self._bent
        n[b] = acc[b] / np.maximum(np.linalg.norm(acc[b], axis=1, keepdims=True), 1e-12)
        return self._pitch(v, lower, upper), self._pitch(n, lower, upper, turn_only=True)

    def _deform(self, blink, lower_dy, lower_dx, markers, neutral) -> np.ndarray:
        v = self.mesh.vertices.copy()
        if blink or lower_dy or lower_dx:
            self.lids(v, blink, lower_dy, lower_dx)
        if markers is not None:
            d = np.asarray(markers, dtype=float) - (0.0 if neutral is None else neutral)
            if d.shape != (N_MARKERS, 3):
                raise ValueError(f"markers: expected ({N_MARKERS}, 3) positions, got {d.shape}")
            v[self._skin_idx] += self._skin_w @ d
            v[self._jaw] += d[6]
        return v

    def _pitch(self, v: np.ndarray, lower: float, upper: float, turn_only: bool = False):
        """Turn the head about the upper neck, then head and neck about the lower neck."""
        mesh = self.mesh
        if mesh.weights is not None and mesh.pivots is not None:
            for deg, key, pivot in (
                (upper, "upper_neck", mesh.pivots[0]),
                (lower, "lower_neck", mesh.pivots[1]),
            ):
                if deg:  # linear blend of the turned and the still vertex, by the weight
                    w = mesh.weights[key]
                    idx = np.flatnonzero(w > 0)
                    c = 0.0 if turn_only else pivot
                    turned = (v[idx] - c) @ pitch_matrix(float(deg)).T + c
                    v[idx] += w[idx, None] * (turned - v[idx])
            if turn_only:
                v /= np.maximum(np.linalg.norm(v, axis=1, keepdims=True), 1e-12)
            return v
        for deg, idx, pivot in (
            (upper, self._head, UPPER_NECK),
            (lower, self._moved, LOWER_NECK),
        ):
            if deg:
                c = 0.0 if turn_only else pivot
                v[idx] = (v[idx] - c) @ pitch_matrix(float(deg)).T + c
        return v

    def anchor_positions(self, vertices: np.ndarray) -> np.ndarray:
        """The seven anchors' positions in a posed vertex array."""
        return vertices[self.mesh.anchors]


LOWER_RAISE = 0.17  # the lower lid's rise at dy = 1, in closing turns (as the parametric lid)
LOWER_SLIDE_DEG = 10.0  # its turn towards the nose at dx = 1


def hm08_lids(mesh: Mesh, vertices: np.ndarray, blink: float, dy: float, dx: float) -> None:
    """The hm08 lids: each upper lid's skin turned about its eye's centre by
    ``blink · close_deg · weight``, the lower lid's raised by ``dy`` and slid by ``dx``."""
    from perceptlab.stimuli.mesh.hm08.lids import rot_x, rot_y

    assert mesh.weights is not None
    rest = mesh.vertices
    for k, eye in enumerate(mesh.eyes):
        c = np.asarray(eye.centre)
        w = mesh.weights[f"lid{k}u"]
        idx = mesh.groups[f"lid{k}u"]
        vertices[idx] = rot_x(rest[idx], c, blink * mesh.close_deg[k] * w[idx])
        if dy or dx:
            w = mesh.weights[f"lid{k}l"]
            idx = mesh.groups[f"lid{k}l"]
            p = rot_x(vertices[idx], c, -dy * LOWER_RAISE * mesh.close_deg[k] * w[idx])
            vertices[idx] = rot_y(p, c, dx * eye.nose * LOWER_SLIDE_DEG * w[idx])


@lru_cache(maxsize=8)
def _rig(name: str, detail: float) -> Rig:
    return Rig(head_mesh(name, detail))
