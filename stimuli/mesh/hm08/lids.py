"""The hm08 heads' eyes and lids: the renderer's eyeballs in place of hm08's placeholders, the
lids' weights, their lash line, and the angle that closes each upper lid.

The placeholder eyeballs of hm08 are replaced by the renderer's eyes (iris, pupil, limbus,
cornea bulge) at the helpers' centres, :data:`EYE_INSET_MM` inside their radius so the lids
rest on them. The upper lid's skin is weighted by ``orbicularis03``, the lower lid's by
``orbicularis04`` (the rig's default weights). A blink turns the upper lid's skin about the
x axis through the eye's centre by ``w · θ_close · weight`` (:func:`rot_x`), so it slides over
the eyeball as a real lid does; ``θ_close`` is found per character by bisection: the smallest
angle at which a frontal view of the eye shows no eyeball pixel, plus
:data:`CLOSE_MARGIN_DEG`.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from perceptlab.stimuli.mesh import parts as P
from perceptlab.stimuli.mesh.hm08 import EYE_L, EYE_R, HM08, SKIN
from perceptlab.stimuli.mesh.raster import Camera, rasterize

if TYPE_CHECKING:
    from perceptlab.stimuli.mesh.characters import Shape3D
    from perceptlab.stimuli.mesh.geometry import Mesh

CLOSE_MARGIN_DEG = 1.5
EYE_INSET_MM = 0.5
LID_MIN_WEIGHT = 0.02


def rot_x(points: np.ndarray, centre, deg) -> np.ndarray:
    """``points`` turned about the x axis through ``centre`` by ``deg`` (each; positive: the
    front of the eye moves down, as a closing upper lid)."""
    a = np.radians(deg)
    c, s = np.cos(a), np.sin(a)
    p = points - centre
    y = p[:, 1] * c - p[:, 2] * s
    z = p[:, 1] * s + p[:, 2] * c
    return np.column_stack([p[:, 0], y, z]) + centre


def rot_y(points: np.ndarray, centre, deg) -> np.ndarray:
    """``points`` turned about the y axis through ``centre`` (positive: the front moves +x)."""
    a = np.radians(deg)
    c, s = np.cos(a), np.sin(a)
    p = points - centre
    x = p[:, 0] * c + p[:, 2] * s
    z = -p[:, 0] * s + p[:, 2] * c
    return np.column_stack([x, p[:, 1], z]) + centre


def eyes_of(head: HM08, v0: np.ndarray, sh: Shape3D) -> list[P.Eye]:
    """The right and left eyes of the character ``sh`` whose rest vertices are ``v0``: at the
    helpers' centres, looking ahead."""
    out = []
    for kind_eye in (EYE_R, EYE_L):
        c = head.helper_centre(kind_eye, v0)
        idx = np.unique(head.triangles[head.kind == kind_eye])
        radius = float(np.linalg.norm(v0[idx] - c, axis=1).mean()) - EYE_INSET_MM
        out.append(
            P.Eye(tuple(c), radius, 1.0 if c[0] < 0 else -1.0, sh.fissure_half_width,
                  sh.upper_open_deg, sh.lower_open_deg, (0.0, 0.0, 1.0))
        )  # fmt: skip
    return out


def lid_weights(head: HM08, on_skin: np.ndarray) -> dict[str, np.ndarray]:
    """Each lid's weight per vertex (``lid0u``: the right eye's upper lid …), the rig's, on the
    skin only and none below :data:`LID_MIN_WEIGHT` (their faint tails, far from the lid, left
    out)."""
    w = head.weights
    lid_w = {
        "lid0u": w["orbicularis03.R"],
        "lid1u": w["orbicularis03.L"],
        "lid0l": w["orbicularis04.R"],
        "lid1l": w["orbicularis04.L"],
    }
    return {k: np.where(a > LID_MIN_WEIGHT, a, 0.0) * on_skin for k, a in lid_w.items()}


def _opening(v, tris, material, eye: P.Eye):
    """A function: points' distance (mm, in a frontal view) from the eye's visible eyeball."""
    from scipy.spatial import cKDTree

    c = np.asarray(eye.centre)
    cam = Camera.look_at(c + [0, 0, 3000.0], c, fov_y_deg=1.0, width=240, height=160)
    parts_v = np.concatenate([v, P.eyeball(eye, 5.0)[0]])
    n = len(v)
    ev_t = P.eyeball(eye, 5.0)[1] + n
    all_t = np.concatenate([tris, ev_t])
    mat = np.concatenate([material, np.full(len(ev_t), P.EYE, np.int8)])
    x, y, q = cam.project(parts_v)
    r = rasterize(x, y, q, all_t, cam.width, cam.height)
    pix = r.pix[mat[r.tri] == P.EYE]
    py, px = np.divmod(pix, cam.width)
    tree = cKDTree(np.column_stack([px + 0.5, py + 0.5]))
    mm = cam.mm_per_px(3000.0)

    def distance(points: np.ndarray) -> np.ndarray:
        xs, ys, _ = cam.project(points)
        return tree.query(np.column_stack([xs, ys]))[0] * mm

    return distance


def lash_line(
    verts: np.ndarray,
    v0: np.ndarray,
    tris: np.ndarray,
    kind: np.ndarray,
    material: np.ndarray,
    eyes: list[P.Eye],
    lid_w: dict[str, np.ndarray],
) -> tuple[np.ndarray, np.ndarray]:
    """Per vertex of ``v0`` (rest, ``verts`` the same with the hair's volume), the shader's
    ``lash``: its distance (mm, frontal view) from its eye's opening and 1 on an upper lid,
    ``(99, 0)`` off the lids; and the lids' vertices (those of skin triangles touching one)."""
    lash = np.tile([99.0, 0.0], (len(v0), 1))
    on_lids = []
    for k, eye in enumerate(eyes):
        opening = _opening(verts, tris, material, eye)
        for part, upper in (("l", 0.0), ("u", 1.0)):
            idx = np.flatnonzero(lid_w[f"lid{k}{part}"] > 0)
            touched = np.unique(tris[np.isin(tris, idx).any(axis=1) & (kind == SKIN)])
            lash[touched] = np.column_stack([opening(v0[touched]), np.full(len(touched), upper)])
            on_lids.append(touched)
    return lash, np.concatenate(on_lids)


def _eye_pixels(v, tris, material, eye: P.Eye, upper_idx, weights, deg: float) -> int:
    """Eyeball pixels a frontal camera sees of one eye with its upper lid turned ``deg``."""
    c = np.asarray(eye.centre)
    p = v.copy()
    p[upper_idx] = rot_x(v[upper_idx], c, deg * weights)
    cam = Camera.look_at(c + [0, 0, 300.0], c, fov_y_deg=9.0, width=120, height=80)
    x, y, q = cam.project(p)
    r = rasterize(x, y, q, tris, cam.width, cam.height)
    return int((material[r.tri] == P.EYE).sum())


def closing_angles(mesh: Mesh) -> tuple[float, float]:
    """The smallest turn (degrees) of each upper lid of ``mesh`` that hides its eyeball from
    the front (a bisection to 80° / 2¹⁴), plus :data:`CLOSE_MARGIN_DEG`."""
    assert mesh.weights is not None
    close = []
    for k, eye in enumerate(mesh.eyes):
        wk = mesh.weights[f"lid{k}u"]
        idx = np.flatnonzero(wk > 0)
        lo, hi = 0.0, 80.0
        for _ in range(14):
            m = 0.5 * (lo + hi)
            seen = _eye_pixels(mesh.vertices, mesh.triangles, mesh.material, eye, idx, wk[idx], m)
            lo, hi = (m, hi) if seen > 0 else (lo, m)
        close.append(hi + CLOSE_MARGIN_DEG)
    return close[0], close[1]
