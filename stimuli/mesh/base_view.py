"""What the mesh renderer's views share: a character's rig, paint and look, a fixed camera at
``SUPERSAMPLE`` × the clip's size, the background, and the cartoon's outlines.

Examples
--------
>>> from perceptlab.stimuli.mesh.raster import Camera
>>> cam = Camera.look_at((0, 0, 600), (0, 0, 0), fov_y_deg=30, width=32, height=24)
>>> view = BaseView("photoreal", cam)
>>> img, q, ids = view.render(view.mesh.vertices, EyeState())
>>> img.shape, bool(np.isfinite(q).any())
((48, 64, 3), True)
"""

from __future__ import annotations

import numpy as np
from perceptlab.stimuli.mesh.characters import character3d
from perceptlab.stimuli.mesh.eye_shading import EyeState
from perceptlab.stimuli.mesh.paint import character_paint
from perceptlab.stimuli.mesh.parts import HAIR, LID_LOWER, LID_UPPER, SKIN
from perceptlab.stimuli.mesh.raster import Camera, rasterize, vertex_normals
from perceptlab.stimuli.mesh.rig import Rig
from perceptlab.stimuli.mesh.shading import shade

SUPERSAMPLE = 2


def character_name(char: object) -> str:
    """A character's name from a schematic :class:`~.face.Character` or a plain string."""
    return str(getattr(char, "name", char))


def _background(look, height: int, width: int) -> np.ndarray:
    top, bottom = (np.asarray(c, dtype=np.float32) for c in look.background)
    t = np.linspace(0.0, 1.0, height, dtype=np.float32)[:, None, None]
    img = top + t * (bottom - top)
    yy, xx = np.mgrid[0:height, 0:width]
    r = np.hypot((xx - width / 2) / width, (yy - height / 2) / height)
    return img * (1.0 - 0.35 * np.clip(r - 0.2, 0, 1)[..., None]).astype(np.float32)


def outline_regions(material: np.ndarray) -> np.ndarray:
    """Outline regions: skin and hair are one surface; lids another; everything else its own."""
    ids = material.astype(np.int16)
    ids[material == HAIR] = SKIN
    ids[(material == LID_LOWER) | (material == LID_UPPER)] = SKIN  # no line at the lid crease
    return ids


def outline_mask(ids: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Boolean mask of cartoon lines: region changes and depth jumps, two pixels wide."""
    edge = np.zeros(ids.shape, bool)
    with np.errstate(invalid="ignore", divide="ignore"):
        for axis in (0, 1):
            a = [slice(None)] * 2
            b = [slice(None)] * 2
            a[axis], b[axis] = slice(None, -1), slice(1, None)
            qa, qb = q[tuple(a)], q[tuple(b)]
            jump = np.abs(qa - qb) > 0.012 * np.maximum(qa, qb)
            e = (ids[tuple(a)] != ids[tuple(b)]) | (jump & np.isfinite(qa) & np.isfinite(qb))
            edge[tuple(a)] |= e
            edge[tuple(b)] |= e
    return edge


class BaseView:
    """A character, its rig and paint, a camera and a background at supersampled size."""

    def __init__(
        self, char: object, camera: Camera, detail: float = 1.0, supersample: int = SUPERSAMPLE
    ) -> None:
        self.name = character_name(char)
        self.char = character3d(self.name)
        self.look = self.char.look
        self.rig = Rig.of(self.name, detail)
        self.mesh = self.rig.mesh
        self.paint = character_paint(self.name, detail)
        self.supersample = supersample
        self.camera = camera.scaled(supersample)
        self.bg = _background(self.look, self.camera.height, self.camera.width)

    def render(
        self, vertices: np.ndarray, state: EyeState, normals: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Supersampled colour image, inverse-depth buffer and outline regions of a pose."""
        cam, mesh = self.camera, self.mesh
        n = vertex_normals(vertices, mesh.triangles) if normals is None else normals
        r = rasterize(*cam.project(vertices), mesh.triangles, cam.width, cam.height)
        img = self.bg.reshape(-1, 3).copy()
        img[r.pix] = shade(mesh, self.look, self.paint, r, vertices, n, cam.eye, state)
        q = np.full(cam.width * cam.height, -np.inf)
        q[r.pix] = r.q
        ids = np.full(cam.width * cam.height, -1, np.int16)
        ids[r.pix] = outline_regions(mesh.material[r.tri])
        shape = (cam.height, cam.width)
        img = img.reshape(*shape, 3)
        if self.look.outline is not None:
            img[outline_mask(ids.reshape(shape), q.reshape(shape))] = self.look.outline
        return img, q, ids
