"""The hm08 heads' mouth: its interior, its corners and line, which lip each vertex belongs to,
and the teeth.

hm08's lips meet over a closed mouth bag; its skin hidden behind the lips' front (by more than
:data:`HIDDEN_MM`, inside the mouth's box) is the mouth's interior (dark), so a smile that
parts the lips shows a dark cavity and the teeth. hm08's teeth sit 15 mm behind the lips'
front and are brought :data:`TEETH_FORWARD_MM` forward; its upper teeth are replaced by the
project's own band (:func:`teeth_band`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from perceptlab.stimuli.mesh import parts as P
from perceptlab.stimuli.mesh.hm08 import HM08, LOWER_TEETH, UPPER_TEETH
from perceptlab.stimuli.mesh.hm08.shape import smoothstep
from perceptlab.stimuli.mesh.raster import Camera, rasterize, vertex_normals

HIDDEN_MM = 0.3  # skin this far behind the surface a frontal view sees is the mouth bag's
TEETH_FORWARD_MM = 4.0


def nearest(v: np.ndarray, mask: np.ndarray, x: float, y: float) -> int:
    """The vertex of ``v`` in ``mask`` nearest ``(x, y)`` in a frontal view."""
    d = np.where(mask, (v[:, 0] - x) ** 2 + (v[:, 1] - y) ** 2, np.inf)
    return int(np.argmin(d))


def teeth(head: HM08, v0: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """hm08's teeth in ``v0`` (rest vertices, moved in place) brought forward so a smile shows
    them, and the band (vertices, triangles) that replaces the upper ones: hm08's are a coarse
    placeholder (front and back faces sharing vertices, so their normals turn away and they
    light grey)."""
    for tooth, shift in (
        (UPPER_TEETH, (0.0, -1.5, TEETH_FORWARD_MM)),
        (LOWER_TEETH, (0.0, 0.0, TEETH_FORWARD_MM)),
    ):
        v0[np.unique(head.triangles[head.kind == tooth])] += shift
    return teeth_band(v0[np.unique(head.triangles[head.kind == UPPER_TEETH])])


def teeth_band(teeth: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """:func:`~.parts.upper_teeth` where hm08's upper teeth (vertices ``teeth``) are: their
    half-width, the front's depth and arch (a fit of the frontmost vertex per 2 mm of x), and
    the incisal edge of the front ones."""
    x, y, z = teeth.T
    half = float(np.abs(x).max())
    bins = np.floor(np.abs(x) / 2.0).astype(int)
    front = np.array([z[bins == b].max() for b in np.unique(bins)])
    centre = np.array([2.0 * b + 1.0 for b in np.unique(bins)])
    curve, front_z = np.polyfit(centre**2, front, 1)
    edge = float(y[(np.abs(x) < 6.0) & (z > front_z - 4.0)].min())
    return P.upper_teeth(half, edge, float(front_z), float(-curve))


def lip_sides(v, tris, front, side, mouth_y: float, half_width: float) -> np.ndarray:
    """``side`` (+1 upper lip, −1 lower) with each lip's front, between the corners, on one
    side: the majority side of its connected piece of ``front`` skin near the mouth."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    box = (
        front
        & (np.abs(v[:, 0]) < 0.8 * half_width)
        & (np.abs(v[:, 1] - mouth_y) < 12.0)
        & (v[:, 2] > 0.0)
    )
    t = tris[box[tris].all(axis=1)]
    edges = np.concatenate([t[:, [0, 1]], t[:, [1, 2]], t[:, [2, 0]]])
    n = len(v)
    graph = coo_matrix((np.ones(len(edges)), (edges[:, 0], edges[:, 1])), shape=(n, n))
    _, label = connected_components(graph, directed=False)
    idx = np.flatnonzero(box)
    vote = np.bincount(label[idx], side[idx], minlength=label.max() + 1)
    out = side.copy()
    out[idx] = np.where(vote[label[idx]] >= 0, 1.0, -1.0)
    return out


def hidden_from_front(v: np.ndarray, tris: np.ndarray, top: float, bottom: float) -> np.ndarray:
    """How far (mm) each vertex between heights ``top`` and ``bottom`` lies behind the surface
    a frontal view sees at its position (0 where it is that surface).

    The front surface's depth at a vertex is that of the triangle seen at its pixel, taken at
    the vertex's exact screen position (its plane's inverse depth is affine on screen), so a
    coarse image is enough.
    """
    mid = 0.5 * (top + bottom)
    fov = 2 * np.degrees(np.arctan(0.5 * (top - bottom) / 3000.0))
    height = 320
    width = int(height * 110.0 / (top - bottom))  # ±55 mm across
    cam = Camera.look_at(
        (0.0, mid, 3000.0), (0.0, mid, 0.0), fov_y_deg=fov, width=width, height=height
    )
    x, y, q = cam.project(v)
    p = v[tris]  # only the triangles in the box (the rest of the body is out of view)
    near = (np.abs(p[:, :, 0]) < 60.0).any(axis=1) & (p[:, :, 1] < top + 5).any(axis=1)
    near &= (p[:, :, 1] > bottom - 5).any(axis=1)
    box = tris[near]
    r = rasterize(x, y, q, box, cam.width, cam.height)
    owner = np.full(cam.width * cam.height, -1)
    owner[r.pix] = r.tri
    band = (v[:, 1] < top) & (v[:, 1] > bottom) & (np.abs(v[:, 0]) < 55.0)
    idx = np.flatnonzero(band)
    px = np.clip(np.floor(x[idx]).astype(int), 0, cam.width - 1)
    py = np.clip(np.floor(y[idx]).astype(int), 0, cam.height - 1)
    t = owner[py * cam.width + px]
    ok = t >= 0
    idx, t = idx[ok], box[t[ok]]
    # Barycentric coordinates of each vertex in its seen triangle, on screen.
    x0, y0 = x[t[:, 0]], y[t[:, 0]]
    e1x, e1y = x[t[:, 1]] - x0, y[t[:, 1]] - y0
    e2x, e2y = x[t[:, 2]] - x0, y[t[:, 2]] - y0
    dx, dy = x[idx] - x0, y[idx] - y0
    det = e1x * e2y - e1y * e2x
    b1 = (dx * e2y - dy * e2x) / det
    b2 = (e1x * dy - e1y * dx) / det
    qs = q[t[:, 0]] + b1 * (q[t[:, 1]] - q[t[:, 0]]) + b2 * (q[t[:, 2]] - q[t[:, 0]])
    out = np.zeros(len(v))
    out[idx] = np.clip(1.0 / q[idx] - 1.0 / np.maximum(qs, 1e-12), 0.0, None)
    return out


@dataclass(frozen=True)
class Mouth:
    """What :func:`find_mouth` finds on a head at rest (mm; arrays per vertex)."""

    inside: np.ndarray  # (n,) bool: the mouth bag, hidden behind the lips
    interior: np.ndarray  # (n,) its darkness, 0–1 (the shader's ``Mesh.interior``)
    y: float  # the mouth's height at the midline
    half_width: float  # half the distance between the corners
    corners: tuple[int, int]  # the front skin's vertices at the right and left corner
    line: tuple[np.ndarray, np.ndarray]  # (x, y) of the mouth line, corner to corner
    side: np.ndarray  # (n,) +1 upper lip's side of the mouth line, −1 lower, 0 off the skin


def find_mouth(
    v0: np.ndarray, skin_t: np.ndarray, on_skin: np.ndarray, nose_tip: float, chin: float
) -> Mouth:
    """The mouth of the head whose rest vertices are ``v0`` (``skin_t`` its skin's triangles,
    ``on_skin`` their vertices), between the nose's tip and the chin (heights, mm)."""
    n0 = len(v0)
    # The mouth's interior: skin of the lower face hidden from a frontal view (the mouth bag
    # behind the closed lips), found with a depth buffer of the skin seen from the front.
    behind = hidden_from_front(v0, skin_t, nose_tip - 12.0, chin + 12.0)
    inside = (behind > HIDDEN_MM) & on_skin & (np.abs(v0[:, 0]) < 40.0) & (v0[:, 2] > -45.0)
    core = np.flatnonzero(inside & (np.abs(v0[:, 0]) < 4.0))
    mouth_y = float(v0[core[np.argmax(v0[core, 2])], 1])
    # The lips' seam: interior vertices sharing a triangle with a visible one (the bag meets
    # the face only there); its outermost vertices on either side are the corners.
    seen_in = inside[skin_t]
    border = skin_t[seen_in.any(axis=1) & ~seen_in.all(axis=1)]
    seam = np.zeros(n0, bool)
    seam[border.ravel()] = True
    seam &= inside & (np.abs(v0[:, 1] - mouth_y) < 8.0)
    seam_idx = np.flatnonzero(seam)
    # Hidden creases beside the mouth (the cheeks' folds) are not the seam: it runs out from
    # the midline without a gap.
    reach = []
    for sgn in (-1.0, 1.0):
        xs = np.sort(np.abs(v0[seam_idx, 0])[np.sign(v0[seam_idx, 0]) * sgn >= 0])
        gaps = np.flatnonzero(np.diff(xs) > 4.0)
        reach.append(xs[gaps[0]] if len(gaps) else xs[-1])
    seam_idx = seam_idx[
        (v0[seam_idx, 0] >= -reach[0] - 1e-9) & (v0[seam_idx, 0] <= reach[1] + 1e-9)
    ]
    corner_r = int(seam_idx[np.argmin(v0[seam_idx, 0])])
    corner_l = int(seam_idx[np.argmax(v0[seam_idx, 0])])
    # The seam zigzags between the two lips' vertices: the mouth line is its fit y = a + b x².
    xs, ys = v0[seam_idx, 0], v0[seam_idx, 1]
    b_, a_ = np.polyfit(xs**2, ys, 1)
    line_x = np.linspace(v0[corner_r, 0], v0[corner_l, 0], 21)
    line_y = a_ + b_ * line_x**2
    mw = 0.5 * (v0[corner_l, 0] - v0[corner_r, 0])
    # The mouth bag darkens with depth behind the lips (its back is in shadow).
    # Even its edge, hidden at rest, is in the lips' shade once they part (lit lip paint
    # there read as a pink lining in a smile).
    interior = np.where(inside, 0.4 + 0.6 * smoothstep(behind, HIDDEN_MM, 2.0), 0.0)
    # Far behind the lips only the throat's inside is seen, through parted lips (the cartoons'
    # smoothed mouth bag no longer closes it off): dark as the back of a mouth.
    throat = (behind > HIDDEN_MM) & on_skin & (np.abs(v0[:, 0]) < 40.0) & (v0[:, 2] <= -45.0)
    interior[throat] = 1.0
    # Move the corner anchors to the skin surface: the front vertex nearest each corner.
    for_anchor = on_skin & ~inside & (v0[:, 2] > -40.0)
    corner_r = nearest(v0, for_anchor, v0[corner_r, 0], v0[corner_r, 1])
    corner_l = nearest(v0, for_anchor, v0[corner_l, 0], v0[corner_l, 1])
    # The side of the mouth line: +1 above, −1 below (the lower lip's), on every skin vertex.
    mid_line = np.interp(v0[:, 0], line_x, line_y)
    side = np.where(v0[:, 1] >= mid_line, 1.0, -1.0) * on_skin
    # The line is a fit: the upper lip's tubercle dips below it at the midline. Between the
    # corners the lips' fronts are two separate pieces of mesh; each vertex takes its piece's
    # side, else the tubercle would follow the lower lip and stretch across the parted lips.
    side = lip_sides(v0, skin_t, on_skin & ~inside, side, mouth_y, mw)
    # Inside the mouth the lips' linings face each other: the upper one down, the lower up.
    n_rest = vertex_normals(v0, skin_t)
    lining = inside & (np.abs(n_rest[:, 1]) > 0.3)
    side[lining] = -np.sign(n_rest[lining, 1])
    return Mouth(
        inside=inside,
        interior=interior,
        y=mouth_y,
        half_width=float(mw),
        corners=(corner_r, corner_l),
        line=(line_x, line_y),
        side=side,
    )
