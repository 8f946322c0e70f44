"""The part of the blink view a blink changes: the box around the eyes, drawn per lid state over
what is drawn once.

Notes
-----
Everything but the lids is static, so it is rasterized and shaded once per character and size
(with the eyeballs' lighting, which the lids' shadow only scales), and so are the lid triangles
an upper-lid state leaves as they are (:meth:`EyeBox._still_layer`). A lid state rasterizes
only the rest of the lids over that cached depth buffer, shades them, and re-shades the eyeball
pixels they leave uncovered (the upper lid's shadow moves with it), in the box the lids can
reach (:attr:`EyeBox.rows` × the eyes' columns) at the supersampled size.

Examples
--------
>>> from perceptlab.stimuli.mesh.views import blink_camera
>>> box = EyeBox("photoreal", blink_camera("photoreal", 48, 64))
>>> box._draw_state((1.0, 0.0, 0.0)).shape[2], box.rows.stop <= 48
(3, True)
"""

from __future__ import annotations

import numpy as np
from perceptlab.stimuli.mesh.base_view import BaseView, outline_mask, outline_regions
from perceptlab.stimuli.mesh.eye_shading import (
    EyeState,
    eye_angles,
    eye_coordinates,
    eye_terms,
    lid_shadow,
)
from perceptlab.stimuli.mesh.parts import EYE
from perceptlab.stimuli.mesh.raster import Camera, downsample, rasterize, vertex_normals
from perceptlab.stimuli.mesh.shading import shade


class EyeBox(BaseView):
    """A character's eyes seen by ``camera``: the static frame and any lid state's box."""

    def __init__(self, char: object, camera: Camera) -> None:
        super().__init__(char, camera)
        mesh, s, cam = self.mesh, self.supersample, self.camera
        height, width = camera.height, camera.width
        moved = np.zeros(len(mesh.vertices), bool)
        moved[self.rig.lid_vertices] = True
        # Triangles a lid state changes: any of their vertices moves.
        lid_tris = np.flatnonzero(moved[mesh.triangles].any(axis=1))
        lid_v = np.unique(mesh.triangles[lid_tris])
        near = np.zeros(len(mesh.vertices), bool)
        near[lid_v] = True
        # Their vertices' normals change too: they are summed over every triangle around them.
        ring = mesh.triangles[near[mesh.triangles].any(axis=1)]
        self._lids = (lid_v, lid_tris, ring)
        rest = mesh.vertices
        normals = self.rig.rest_normals
        # The box a blink can change: every lid state lies between open and these two.
        reach = [rest[lid_v]]
        for w, dy, dx in ((1.0, 1.0, 1.0), (1.0, 0.0, 1.0), (0.5, 1.0, 0.0), (1.0, 1.0, 0.0)):
            v = rest.copy()
            self.rig.lids(v, w, dy, dx)
            reach.append(v[lid_v])
        xs, ys, _ = cam.project(np.concatenate(reach))
        r0 = max(int(np.floor(ys.min() / s)) - 2, 0)
        r1 = min(int(np.ceil(ys.max() / s)) + 2, height)
        c0 = max(int(np.floor(xs.min() / s)) - 2, 0)
        c1 = min(int(np.ceil(xs.max() / s)) + 2, width)
        self.rows = slice(r0, r1)
        """Frame rows a blink can change; everything else is the static frame."""
        self._cols = slice(c0, c1)
        # Everything but the lids, rasterized and shaded once.
        static = np.setdiff1d(np.arange(len(mesh.triangles)), lid_tris)
        r = rasterize(*cam.project(rest), mesh.triangles[static], cam.width, cam.height)
        r.tri = static[r.tri]
        img = self.bg.reshape(-1, 3).copy()
        img[r.pix] = shade(mesh, self.look, self.paint, r, rest, normals, cam.eye, EyeState())
        q = np.full(cam.width * cam.height, -np.inf)
        q[r.pix] = r.q
        ids = np.full(cam.width * cam.height, -1, np.int16)
        ids[r.pix] = outline_regions(mesh.material[r.tri])
        shape = (cam.height, cam.width)
        img, q, ids = img.reshape(*shape, 3), q.reshape(shape), ids.reshape(shape)
        full = img.copy()
        if self.look.outline is not None:
            full[outline_mask(ids, q)] = self.look.outline
        # The hi-res box (one pixel of context each side, for outlines) and its eyeball pixels.
        a, b, e, f = r0 * s - 1, r1 * s + 1, c0 * s - 1, c1 * s + 1
        a, e, b, f = max(a, 0), max(e, 0), min(b, cam.height), min(f, cam.width)
        self._box = (a, b, e, f)
        self._img = np.ascontiguousarray(img[a:b, e:f].reshape(-1, 3))
        self._q = np.ascontiguousarray(q[a:b, e:f].ravel())
        self._ids = np.ascontiguousarray(ids[a:b, e:f].ravel())
        py, px = np.divmod(r.pix, cam.width)
        inbox = (mesh.material[r.tri] == EYE) & (py >= a) & (py < b) & (px >= e) & (px < f)
        er = r.subset(inbox)
        er.pix = (py[inbox] - a) * (f - e) + (px[inbox] - e)
        lit, glint = eye_terms(mesh, self.look, er, rest, normals, cam.eye)
        eye_local, which = eye_coordinates(mesh, er)
        self._eye = (er.pix, lit, glint, which, *eye_angles(mesh, eye_local, which))
        self._still = self._still_layer()
        self._frame = downsample(full, s).astype(np.float32)
        """The static frame (float32 RGB at the clip's size); its :attr:`rows` are redrawn."""

    def _lid_pose(self, blink: float, dy: float, dx: float) -> tuple[np.ndarray, np.ndarray]:
        """Vertices and normals of one lid state (new normals only around the lids)."""
        lid_v, _, ring = self._lids
        v = self.mesh.vertices.copy()
        self.rig.lids(v, blink, dy, dx)
        normals = self.rig.rest_normals.copy()
        acc = vertex_normals(v, ring, unit=False)
        normals[lid_v] = acc[lid_v] / np.maximum(
            np.linalg.norm(acc[lid_v], axis=1, keepdims=True), 1e-12
        )
        return v, normals

    def _lid_pass(
        self, tris: np.ndarray, state: EyeState, under: tuple[np.ndarray, ...]
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Rasterize and shade the triangles ``tris`` of one lid state over ``under`` (the box's
        flat colours, inverse depth and outline regions); returns the three updated and the
        covered box pixels."""
        mesh, cam = self.mesh, self.camera
        a, b, e, f = self._box
        v, normals = self._lid_pose(state.blink, state.lower_dy, state.lower_dx)
        x, y, q = cam.project(v)
        img, qs, ids = (u.copy() for u in under)
        r = rasterize(x - e, y - a, q, mesh.triangles[tris], f - e, b - a, depth=under[1])
        r.tri = tris[r.tri]
        img[r.pix] = shade(mesh, self.look, self.paint, r, v, normals, cam.eye, state)
        qs[r.pix] = r.q
        ids[r.pix] = outline_regions(mesh.material[r.tri])
        return img, qs, ids, r.pix

    def _still_layer(self) -> tuple[np.ndarray, ...]:
        """The lid triangles an upper-lid-only state leaves as they are, drawn once at rest.

        With the lower lid at rest (``dy = dx = 0``) a state moves only the upper lids'
        vertices, and changes the normals only of the vertices of the triangles around them:
        every lid triangle with none of those vertices is drawn exactly as at rest, so it is
        rasterized once here and each such state rasterizes only the others over it (and
        re-shades only the eyeball pixels it does not cover). Blinks whose lower lid moves
        with the upper one (the model's blinks of blink-profiles) draw every lid triangle.
        """
        mesh = self.mesh
        lid_v, lid_tris, _ = self._lids
        upper = np.zeros(len(mesh.vertices), bool)
        upper[np.concatenate([mesh.groups[f"lid{k}u"] for k in (0, 1)])] = True
        bent = np.zeros(len(mesh.vertices), bool)  # normals a moving upper lid changes
        bent[mesh.triangles[upper[mesh.triangles].any(axis=1)]] = True
        changed = bent[mesh.triangles[lid_tris]].any(axis=1)
        moving, still = lid_tris[changed], lid_tris[~changed]
        img, qs, ids, covered = self._lid_pass(still, EyeState(), (self._img, self._q, self._ids))
        eye = self._eye
        open_ = ~np.isin(eye[0], covered)
        return moving, (img, qs, ids), tuple(part[open_] for part in eye)

    def _box_hi(self, blink: float, dy: float, dx: float, *, layered: bool = True) -> np.ndarray:
        """The supersampled box around the eyes for one lid state (``layered=False``: every lid
        triangle drawn afresh, the reference the layered drawing equals)."""
        a, b, e, f = self._box
        state = EyeState(blink, dy, dx)
        if layered and dy == 0.0 and dx == 0.0:  # lower lids at rest: drawn once (_still_layer)
            tris, under, eye = self._still
        else:
            tris, under, eye = self._lids[1], (self._img, self._q, self._ids), self._eye
        img, qs, ids, drawn = self._lid_pass(tris, state, under)
        covered = np.zeros(len(img), bool)
        covered[drawn] = True
        pix, lit, glint, which, phi, psi = eye
        free = ~covered[pix]  # eyeball pixels no lid triangle of this pass hides
        shadow = lid_shadow(self.mesh, which[free], phi[free], psi[free], state)
        img[pix[free]] = np.clip(lit[free] * shadow[:, None] + glint[free], 0.0, 1.0) * 255.0
        img = img.reshape(b - a, f - e, 3)
        if self.look.outline is not None:
            img[outline_mask(ids.reshape(b - a, f - e), qs.reshape(b - a, f - e))] = (
                self.look.outline
            )
        return img

    def _draw_state(self, key: tuple[float, float, float]) -> np.ndarray:
        """One lid state's columns of :attr:`rows` (the eyes'), as 8-bit RGB."""
        s = self.supersample
        a, _, e, _ = self._box
        box = self._box_hi(*key)
        r0, r1, c0, c1 = self.rows.start, self.rows.stop, self._cols.start, self._cols.stop
        inner = box[r0 * s - a : r1 * s - a, c0 * s - e : c1 * s - e]
        return np.clip(downsample(inner, s) + 0.5, 0, 255).astype(np.uint8)
