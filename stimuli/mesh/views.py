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
§2.3: 6 cm between the eyes at the thesis's clip size). A blink frame redraws only the rows the
lids can reach (:attr:`MeshEyes.rows`, the strip interface of the schematic view), and in them
only the box around the eyes, over what is drawn once (:mod:`~.eye_box`).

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
from perceptlab.stimuli.mesh.base_view import SUPERSAMPLE, BaseView, character_name
from perceptlab.stimuli.mesh.eye_box import EyeBox
from perceptlab.stimuli.mesh.eye_shading import EyeState
from perceptlab.stimuli.mesh.raster import Camera, downsample
from perceptlab.stimuli.mesh.rig import Rig
from perceptlab.stimuli.pipeline.build import ClipSpec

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


class MeshEyes(EyeBox):
    """The blink view of a 3-D character (the strip interface of :class:`~.face.EyeRegion`)."""

    def __init__(self, char: object, height: int, width: int) -> None:
        super().__init__(char, blink_camera(character_name(char), height, width))
        self._drawn = lru_cache(maxsize=STATES_KEPT)(self._draw_state)
        self._frame[self.rows] = self.draw_strip(0.0)
        self.base_u8 = np.clip(self._frame + 0.5, 0, 255).astype(np.uint8)
        """The frame outside :attr:`rows`, as every frame has it."""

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

    def draw(self, blink: float, lower_dy: float = 0.0, lower_dx: float = 0.0) -> np.ndarray:
        """One frame: ``uint8`` RGB. ``blink`` 0 open … 1 closed; lower-lid offsets in [0, 1]."""
        frame = self._frame.copy()
        frame[self.rows] = self.draw_strip(blink, lower_dy, lower_dx)
        return np.clip(frame + 0.5, 0, 255).astype(np.uint8)


class MeshFace(BaseView):
    """The smile view of a 3-D character; :meth:`draw` takes the smile's marker positions."""

    def __init__(self, char: object, height: int, width: int) -> None:
        # Small frames get a coarser skin grid: triangles of about the same size in pixels.
        detail = float(np.clip(SMILE_DETAIL * 240.0 / height, SMILE_DETAIL, 3.0).round(1))
        ss = 1 if height >= LARGE_SMILE_HEIGHT else SUPERSAMPLE
        super().__init__(char, smile_camera(character_name(char), height, width), detail, ss)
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
    from perceptlab.stimuli.mesh import paint, rig

    for cached in (
        mesh_eyes, mesh_face, rig._rig, paint._paint, mesh.build_head, mesh._profiles,
        mesh._hm08_head,
    ):  # fmt: skip
        cached.cache_clear()
