"""The mesh renderer's two views, drop-in replacements for the schematic ones of :mod:`~.face`:
:class:`MeshEyes` (the blink view, like :class:`~.face.EyeRegion`) and :class:`MeshFace` (the
smile view: the whole head in a three-quarter view).

Both render with the numpy rasterizer of :mod:`~.raster` at ``SUPERSAMPLE`` × the clip's size
and box-filter down (anti-aliasing), with a fixed camera and fixed lights per view, so a frame
is a pure function of its channel values; the build's 300 fps + 10-frame motion blur and the
encoder are the schematic path's, unchanged.

Notes
-----
Blink view: the camera faces the character and is placed so that the pupils are
:data:`INTEROCULAR_FRACTION` of the frame width apart, as in the schematic view (thesis Ch2
§2.3: 6 cm between the eyes at the thesis's clip size). Everything but the lids is static, so it
is rasterized once per character and size, and so are the lid triangles an upper-lid state
leaves as they are (:meth:`MeshEyes._still_layer`); a blink frame rasterizes only the rest of
the lids over that cached depth buffer, re-shades the eyeballs they leave uncovered (the upper
lid's shadow moves with it) and redraws the rows the lids can reach (:attr:`MeshEyes.rows`,
the strip interface of the schematic view).

Smile view: camera 1 m from the head, turned :data:`YAW_DEG` to the character's left so motion
in depth moves the image, framing the head and neck with room for the pitch of Ch4's head
motion; every frame is posed and rasterized in full.

Examples
--------
>>> view = MeshEyes("photoreal", 48, 64)
>>> view.draw(1.0).shape
(48, 64, 3)
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace
from functools import lru_cache

import numpy as np
from perceptlab.stimuli.mesh.characters import character3d
from perceptlab.stimuli.mesh.parts import EYE, HAIR, LID_LOWER, LID_UPPER, SKIN
from perceptlab.stimuli.mesh.raster import Camera, downsample, rasterize, vertex_normals
from perceptlab.stimuli.mesh.rig import Rig
from perceptlab.stimuli.mesh.shading import (
    EyeState,
    character_paint,
    eye_angles,
    eye_coordinates,
    eye_terms,
    lid_shadow,
    shade,
)
from perceptlab.stimuli.pipeline.build import ClipSpec

SUPERSAMPLE = 2
LARGE_SMILE_HEIGHT = 400
"""From this clip height up the smile view renders at the clip's size (no supersampling): its
triangles are then several pixels wide and a frame costs a quarter as much."""
RENDERERS = {"schematic": "schematic", "mesh": "mesh"}
"""Values of the ``render`` make key (lower-cased spelling → renderer)."""
INTEROCULAR_FRACTION = 0.44
STATE_DECIMALS = 3
STATES_KEPT = 2048  # lid states remembered per blink view (about 40 KB each at 320 × 240)
YAW_DEG = 18.0
SMILE_DETAIL = 1.4
"""Skin grid spacing of the smile view's mesh relative to the blink view's (its face is
smaller in the frame, so coarser triangles keep about the same size in pixels)."""


def _name(char: object) -> str:
    """A character's name from a schematic :class:`~.face.Character` or a plain string."""
    return str(getattr(char, "name", char))


def _background(look, height: int, width: int) -> np.ndarray:
    top, bottom = (np.asarray(c, dtype=np.float32) for c in look.background)
    t = np.linspace(0.0, 1.0, height, dtype=np.float32)[:, None, None]
    img = top + t * (bottom - top)
    yy, xx = np.mgrid[0:height, 0:width]
    r = np.hypot((xx - width / 2) / width, (yy - height / 2) / height)
    return img * (1.0 - 0.35 * np.clip(r - 0.2, 0, 1)[..., None]).astype(np.float32)


def _ids(material: np.ndarray) -> np.ndarray:
    """Outline regions: skin and hair are one surface; lids another; everything else its own."""
    ids = material.astype(np.int16)
    ids[material == HAIR] = SKIN
    ids[(material == LID_LOWER) | (material == LID_UPPER)] = SKIN  # no line at the lid crease
    return ids


def _outline(ids: np.ndarray, q: np.ndarray) -> np.ndarray:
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


class _View:
    """A character, its rig and paint, a camera and a background at supersampled size."""

    def __init__(
        self, char: object, camera: Camera, detail: float = 1.0, supersample: int = SUPERSAMPLE
    ) -> None:
        self.name = _name(char)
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
        ids[r.pix] = _ids(mesh.material[r.tri])
        shape = (cam.height, cam.width)
        img = img.reshape(*shape, 3)
        if self.look.outline is not None:
            img[_outline(ids.reshape(shape), q.reshape(shape))] = self.look.outline
        return img, q, ids


def blink_camera(name: str, height: int, width: int) -> Camera:
    """The blink view's camera: frontal, pupils :data:`INTEROCULAR_FRACTION` of the width apart."""
    mesh = Rig.of(name).mesh
    eye_x = abs(mesh.eyes[0].centre[0])
    eye_z = mesh.eyes[0].centre[2] + mesh.eyes[0].radius
    distance = 550.0
    focal = INTEROCULAR_FRACTION * width * (distance - eye_z) / (2 * eye_x)
    fov = 2 * np.degrees(np.arctan(0.5 * height / focal))
    y = -0.06 * height / focal * (distance - eye_z)  # the eyes a little above the centre
    return Camera.look_at((0, y, distance), (0, y, 0), fov_y_deg=fov, width=width, height=height)


def smile_camera(name: str, height: int, width: int) -> Camera:
    """The smile view's camera: 1 m away, turned :data:`YAW_DEG`, framing the character's head
    from above its hair to below its chin with room for the head motion's pitch."""
    sh = Rig.of(name).mesh.shape
    top = sh.crown_y + (sh.hair_thickness if sh.hair != "none" else 0.0) + 8.0
    bottom = sh.chin_y - 30.0
    half = 0.53 * (top - bottom)
    a = np.radians(YAW_DEG)
    target = np.array([0.0, 0.5 * (top + bottom), -40.0])
    eye = target + 1000.0 * np.array([np.sin(a), 0.03, np.cos(a)])
    fov = 2 * np.degrees(np.arctan(half / 1000.0))
    return Camera.look_at(eye, target, fov_y_deg=fov, width=width, height=height)


class MeshEyes(_View):
    """The blink view of a 3-D character (the strip interface of :class:`~.face.EyeRegion`)."""

    def __init__(self, char: object, height: int, width: int) -> None:
        super().__init__(char, blink_camera(_name(char), height, width))
        mesh, s, cam = self.mesh, SUPERSAMPLE, self.camera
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
        """Frame rows a blink can change; everything else is :attr:`base_u8`."""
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
        ids[r.pix] = _ids(mesh.material[r.tri])
        shape = (cam.height, cam.width)
        img, q, ids = img.reshape(*shape, 3), q.reshape(shape), ids.reshape(shape)
        full = img.copy()
        if self.look.outline is not None:
            full[_outline(ids, q)] = self.look.outline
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
        self._drawn = lru_cache(maxsize=STATES_KEPT)(self._draw_state)
        self._frame[self.rows] = self.draw_strip(0.0)
        self.base_u8 = np.clip(self._frame + 0.5, 0, 255).astype(np.uint8)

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
        ids[r.pix] = _ids(mesh.material[r.tri])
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
            img[_outline(ids.reshape(b - a, f - e), qs.reshape(b - a, f - e))] = self.look.outline
        return img

    def draw_strip(self, blink: float, lower_dy: float = 0.0, lower_dx: float = 0.0) -> np.ndarray:
        """The rows :attr:`rows` of a frame as float32 RGB (the only part a blink changes).

        Lid states are drawn at a resolution of 1e-3 in each channel (the upper lid's margin
        steps 10 µm, a fortieth of a pixel at the thesis's clip size) and remembered across
        clips, as 8-bit images of the columns the eyes span: clips of one design share most
        of their states (785 per character for the 200 clips of blink-profiles).
        """
        key = tuple(round(float(value), STATE_DECIMALS) for value in (blink, lower_dy, lower_dx))
        strip = self._frame[self.rows].copy()
        strip[:, self._cols] = self._drawn(key)
        return strip

    def _draw_state(self, key: tuple[float, float, float]) -> np.ndarray:
        s = SUPERSAMPLE
        a, _, e, _ = self._box
        box = self._box_hi(*key)
        r0, r1, c0, c1 = self.rows.start, self.rows.stop, self._cols.start, self._cols.stop
        inner = box[r0 * s - a : r1 * s - a, c0 * s - e : c1 * s - e]
        return np.clip(downsample(inner, s) + 0.5, 0, 255).astype(np.uint8)

    def draw(self, blink: float, lower_dy: float = 0.0, lower_dx: float = 0.0) -> np.ndarray:
        """One frame: ``uint8`` RGB. ``blink`` 0 open … 1 closed; lower-lid offsets in [0, 1]."""
        frame = self._frame.copy()
        frame[self.rows] = self.draw_strip(blink, lower_dy, lower_dx)
        return np.clip(frame + 0.5, 0, 255).astype(np.uint8)


class MeshFace(_View):
    """The smile view of a 3-D character; :meth:`draw` takes the smile's marker positions."""

    def __init__(self, char: object, height: int, width: int) -> None:
        # Small frames get a coarser skin grid: triangles of about the same size in pixels.
        detail = float(np.clip(SMILE_DETAIL * 240.0 / height, SMILE_DETAIL, 3.0).round(1))
        ss = 1 if height >= LARGE_SMILE_HEIGHT else SUPERSAMPLE
        super().__init__(char, smile_camera(_name(char), height, width), detail, ss)
        self._last: tuple[bytes, np.ndarray] | None = None

    def draw(
        self,
        vertices: np.ndarray,
        blink: float = 0.0,
        lower_deg: float = 0.0,
        upper_deg: float = 0.0,
        *,
        neutral: np.ndarray | None = None,
        weight: float | None = None,
    ) -> np.ndarray:
        """One frame (``uint8`` RGB) for marker positions ``vertices`` (7 × 3, mm).

        ``neutral`` is the marker positions at rest (the displacements drive the mesh; without
        it ``vertices`` are taken as displacements); ``weight`` is accepted for the schematic
        face's signature and unused: the markers carry the whole smile.
        """
        del weight
        markers = np.asarray(vertices, dtype=float)
        rest = None if neutral is None else np.asarray(neutral, dtype=float)
        key = b"".join(
            np.asarray(a, dtype=float).tobytes()
            for a in (markers, 0.0 if rest is None else rest, blink, lower_deg, upper_deg)
        )
        last = self._last
        if last is not None and last[0] == key:  # held poses (lead and tail) cost nothing
            return last[1].copy()
        lo, up = float(lower_deg), float(upper_deg)
        v, n = self.rig.pose_normals(
            blink=float(blink), markers=markers, neutral=rest, lower_deg=lo, upper_deg=up
        )
        img, _, _ = self.render(v, EyeState(float(blink)), n)
        frame = np.clip(downsample(img, self.supersample) + 0.5, 0, 255).astype(np.uint8)
        self._last = (key, frame)
        return frame.copy()


def use_renderer(specs: Sequence[ClipSpec], render: str) -> list[ClipSpec]:
    """``specs`` with ``make["render"] = render`` wherever the model draws a face and the
    stimulus does not choose a renderer itself (how ``perceptlab stimuli build --render``
    switches a whole design without editing its stimulus list).

    Examples
    --------
    >>> specs = [ClipSpec("a", "a.mp4", {}, {"model": "blink"}), ClipSpec("p", "p.mp4", {}, {})]
    >>> [dict(s.make) for s in use_renderer(specs, "mesh")]
    [{'model': 'blink', 'render': 'mesh'}, {}]
    """
    if render not in RENDERERS:
        raise ValueError(f"render: must be one of {sorted(RENDERERS)}, got {render!r}")
    from perceptlab.stimuli.pipeline.render import KEYS

    out = []
    for spec in specs:
        model = str(spec.make.get("model", "placeholder"))
        if "render" in KEYS.get(model, ()) and "render" not in spec.make:
            spec = replace(spec, make={**spec.make, "render": render})
        out.append(spec)
    return out


@lru_cache(maxsize=16)
def mesh_eyes(name: str, height: int, width: int) -> MeshEyes:
    """A cached blink view (its static part is rendered once per character and size)."""
    return MeshEyes(name, height, width)


@lru_cache(maxsize=16)
def mesh_face(name: str, height: int, width: int) -> MeshFace:
    """A cached smile view."""
    return MeshFace(name, height, width)


def clear_caches() -> None:
    """Forget every built mesh, rig, paint and view (a fresh process's state, for timing)."""
    from perceptlab.stimuli.mesh import geometry as mesh
    from perceptlab.stimuli.mesh import rig, shading

    for cached in (mesh_eyes, mesh_face, rig._rig, shading._paint, mesh.build_head, mesh._profiles):
        cached.cache_clear()
