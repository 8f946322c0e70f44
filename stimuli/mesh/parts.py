"""Parts of the 3-D head besides the skin: eyeballs, eyelids, mouth interior, ears, neck, torso
and long hair, each a parametric grid of triangles.

Notes
-----
Eyelids (the blink rig): each lid is a grid on a shell around the eyeball,
``p(φ, ψ) = E + r (k sin φ, cos φ sin ψ, cos φ cos ψ)`` with ``E`` the eye centre, ``r`` a little
more than the eyeball's radius and ``k`` the horizontal stretch that puts the canthi
(``φ = ±φ_max``, ``ψ = 0``) at the fissure's half-width. A lid's rows run from its margin
``ψ_m(φ)`` to a fixed fold angle, so moving the margin slides the lid over the eyeball, as a
real lid rotates over the globe. Open margins are bells over ``u = φ / φ_max``,
``ψ_upper = A_u b(u)``, ``ψ_lower = −A_l b(u)``; with blink weight ``w`` (0 open, 1 closed) the
upper margin is ``(1 − w) ψ_upper + w (ψ_lower − ε)``: the two-blendshape rig of thesis eq. 1.1,
the closed shape being the lower lid's line, as in the schematic renderer. The lower lid's
offsets (Ch2 Exp3) raise its margin by ``0.17 dy (A_u + A_l) b(u)`` and slide its middle towards
the nose by ``0.15 dx φ_max (1 − u²)``. The upper shell is 0.3 mm outside the lower one, so a
closed upper lid overlaps the lower one instead of leaving a crack.

Examples
--------
>>> tris = grid_triangles(3, 4)
>>> tris.shape
(12, 3)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

SKIN, EYE, LID_UPPER, LID_LOWER, MOUTH, TEETH, HAIR, SHIRT = range(8)
"""Material codes, one per triangle."""

LID_PHI = 40  # grid columns across a lid
LID_ROWS = 10  # grid rows from margin to fold
LID_EXTENT_DEG = 108.0  # lids wrap past the canthi (behind the skin) so the corners stay shut
CANTHUS_DEG = 68.0  # φ of the canthi on the lid shell
UPPER_SHELL_MM, LOWER_SHELL_MM = 1.3, 1.0  # lid shells' radii over the eyeball's
EPS_CLOSED_DEG = 0.8


def grid_triangles(rows: int, cols: int, wrap: bool = False, flip: bool = False) -> np.ndarray:
    """Two triangles per grid cell, vertex ``i · cols + j``; counter-clockwise seen from the
    side where rows run downwards and columns to the right (``flip`` reverses that)."""
    j_last = cols if wrap else cols - 1
    i, j = np.meshgrid(np.arange(rows - 1), np.arange(j_last), indexing="ij")
    i, j = i.ravel(), j.ravel()
    jn = (j + 1) % cols
    a, b, c, d = i * cols + j, (i + 1) * cols + j, i * cols + jn, (i + 1) * cols + jn
    tris = np.concatenate([np.stack([a, b, c], 1), np.stack([b, d, c], 1)])
    return tris[:, ::-1].copy() if flip else tris


@dataclass(frozen=True)
class Eye:
    """One eye: centre (mm), eyeball radius, the side its nose is on and its lid shape."""

    centre: tuple[float, float, float]
    radius: float
    nose: float  # +1 if the nose is towards +x from this eye
    fissure_half_width: float
    upper_open_deg: float
    lower_open_deg: float
    gaze: tuple[float, float, float] = (0.0, 0.0, 1.0)

    @property
    def phi_max(self) -> float:
        return np.radians(CANTHUS_DEG)

    def stretch(self, r: float) -> float:
        return self.fissure_half_width / (r * np.sin(self.phi_max))


def _bell(u: np.ndarray, power: float) -> np.ndarray:
    return np.clip(1.0 - np.clip(u, -1.0, 1.0) ** 2, 0.0, 1.0) ** power


def lid_margins(
    eye: Eye, phi: np.ndarray, w: float, dy: float = 0.0, dx: float = 0.0
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Upper and lower margin angles (radians) over ``phi`` and the lower lid's slid ``phi``."""
    u = phi / eye.phi_max
    inside = np.abs(u) < 1
    # The upper lid peaks a little towards the nose; the map keeps the canthi fixed.
    u_up = u + 0.12 * eye.nose * (u * u - 1.0) * inside
    slide = 0.15 * dx * eye.nose * (1.0 - np.clip(u, -1, 1) ** 2)
    u_low = u - slide
    a_u, a_l = np.radians(eye.upper_open_deg), np.radians(eye.lower_open_deg)
    b_low = _bell(u_low, 1.0)
    lower = -a_l * b_low + dy * 0.17 * (a_u + a_l) * b_low
    upper_open = a_u * _bell(u_up, 0.7)
    upper = (1.0 - w) * upper_open + w * (lower - np.radians(EPS_CLOSED_DEG) * b_low)
    return upper, lower, phi + slide * eye.phi_max


def lid_points(eye: Eye, upper: bool, w: float, dy: float = 0.0, dx: float = 0.0) -> np.ndarray:
    """Vertices (``LID_ROWS × LID_PHI × 3``) of one lid at blink weight ``w``."""
    phi = np.radians(np.linspace(-LID_EXTENT_DEG, LID_EXTENT_DEG, LID_PHI))
    up, low, phi_low = lid_margins(eye, phi, w, dy, dx)
    s = np.linspace(0.0, 1.0, LID_ROWS)[:, None]
    if upper:
        r, margin, fold, ph = eye.radius + UPPER_SHELL_MM, up, np.radians(80.0), phi
        psi = fold + (margin - fold) * s  # rows from the fold down to the margin
    else:
        r, margin, fold, ph = eye.radius + LOWER_SHELL_MM, low, np.radians(-75.0), phi_low
        psi = margin + (fold - margin) * s  # rows from the margin down to the fold
    k = eye.stretch(r)
    ph = np.broadcast_to(ph, psi.shape)
    local = np.stack([k * np.sin(ph), np.cos(ph) * np.sin(psi), np.cos(ph) * np.cos(psi)], -1)
    return np.asarray(eye.centre) + r * local


def lid_uv(upper: bool) -> np.ndarray:
    """Per-vertex (u across the lid, s from the margin: 0 at the margin, 1 at the fold)."""
    u = np.linspace(-LID_EXTENT_DEG, LID_EXTENT_DEG, LID_PHI) / CANTHUS_DEG
    s = np.linspace(0.0, 1.0, LID_ROWS)
    s = s[::-1] if upper else s
    U, S = np.meshgrid(u, s)
    return np.stack([U, S], -1).reshape(-1, 2)


def lid_triangles(upper: bool) -> np.ndarray:
    """Triangles of a lid grid (rows from top to bottom in both lids, columns towards +x)."""
    return grid_triangles(LID_ROWS, LID_PHI)


def eyeball(eye: Eye, iris_radius: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Vertices, triangles and per-vertex local coordinates (gaze along +z) of an eyeball.

    The cornea bulges 0.7 mm over the iris so that its highlight moves like a real one.
    """
    theta = np.radians(np.concatenate([np.linspace(0, 40, 12), np.linspace(44, 180, 12)]))
    alpha = np.linspace(-np.pi, np.pi, 36, endpoint=False)
    T, A = np.meshgrid(theta, alpha, indexing="ij")
    local = np.stack([np.sin(T) * np.cos(A), np.sin(T) * np.sin(A), np.cos(T)], -1).reshape(-1, 3)
    perp = np.hypot(local[:, 0], local[:, 1]) * eye.radius
    bulge = 0.7 * np.clip(1 - (perp / iris_radius) ** 2, 0, 1) * (local[:, 2] > 0)
    g = np.asarray(eye.gaze, float) / np.linalg.norm(eye.gaze)
    x_axis = np.cross((0.0, 1.0, 0.0), g)
    x_axis /= np.linalg.norm(x_axis)
    basis = np.stack([x_axis, np.cross(g, x_axis), g])  # rows: local x, y, z in world
    world = (local * (eye.radius + bulge)[:, None]) @ basis + np.asarray(eye.centre)
    # Rows run from the front pole backwards, columns around it: counter-clockwise outside.
    tris = grid_triangles(len(theta), len(alpha), wrap=True)
    return world, tris, local * eye.radius


def mouth_interior(
    half_width: float, mouth_y: float, skin_z, *, jaw: bool
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Mouth cavity and teeth behind the lips: vertices, triangles and materials.

    ``skin_z(x, y)`` gives the skin's rest depth. ``jaw`` selects the lower teeth (which the
    rig moves with the chin) instead of the cavity and upper teeth (rigid with the skull).
    """
    parts = []
    if not jaw:
        parts.append((MOUTH, -half_width - 6, half_width + 6, mouth_y - 16, mouth_y + 12, 11.0))
        parts.append(
            (TEETH, -0.78 * half_width, 0.78 * half_width, mouth_y - 3.0, mouth_y + 7, 4.2)
        )
    else:
        parts.append((TEETH, -0.7 * half_width, 0.7 * half_width, mouth_y - 9, mouth_y - 2.5, 5.0))
    verts, tris, mats = [], [], []
    for material, x0, x1, y0, y1, depth in parts:
        xs, ys = np.linspace(x0, x1, 20), np.linspace(y1, y0, 8)
        Y, X = np.meshgrid(ys, xs, indexing="ij")
        u = X / half_width
        Z = (
            skin_z(X, np.full_like(X, mouth_y))
            - depth
            - (4.0 if material == MOUTH else 3.0) * u * u
        )
        tris.append(grid_triangles(*X.shape) + sum(len(v) for v in verts))
        verts.append(np.stack([X, Y, Z], -1).reshape(-1, 3))
        mats.append(np.full(len(tris[-1]), material))
    return np.concatenate(verts), np.concatenate(tris), np.concatenate(mats)


TOOTH_WIDTHS_MM = (8.6, 6.6, 7.6, 7.0, 6.5)
"""Upper central incisor to second premolar, mesio-distal crown widths (mean adult values)."""


def upper_teeth(
    half_width: float, edge_y: float, front_z: float, curve: float, height: float = 10.0
) -> tuple[np.ndarray, np.ndarray]:
    """The upper teeth's labial faces as one band seen from the front: vertices, triangles.

    The band spans ``|x| <= half_width``; its incisal edge is at ``edge_y`` on the midline,
    rising towards the back teeth, and its front at depth ``front_z − curve · x²`` (the arch).
    Each crown bulges a little between its neighbours (0.35 mm), so the light parts the teeth,
    and leans back towards the gum as upper incisors do; the edge rounds at each crown's
    corners.
    """
    widths = np.asarray(TOOTH_WIDTHS_MM)
    bounds = np.concatenate([[0.0], np.cumsum(widths)])
    xs = np.linspace(-half_width, half_width, 73)
    ax = np.abs(xs)
    k = np.clip(np.searchsorted(bounds, ax, side="right") - 1, 0, len(widths) - 1)
    s = np.clip((ax - bounds[k]) / widths[k], 0.0, 1.0)  # 0 … 1 across each crown
    crown = np.sin(np.pi * s)
    edge = edge_y + 2.0 * (ax / half_width) ** 2 + 0.6 * (1.0 - crown) ** 3
    top = edge_y + height
    rows = np.linspace(0.0, 1.0, 9)  # from the gum (top) down to the edge
    Y = top + rows[:, None] * (edge - top)[None, :]
    Z = front_z - curve * xs**2 - 0.35 * (1.0 - crown) - 0.12 * (Y - edge)
    X = np.broadcast_to(xs, Y.shape)
    verts = np.stack([X, Y, Z], -1).reshape(-1, 3)
    return verts, grid_triangles(*Y.shape)


def ellipsoid(
    centre, radii, rows: int = 16, cols: int = 24, rotate_y_deg: float = 0.0
) -> tuple[np.ndarray, np.ndarray]:
    """A closed ellipsoid (vertices, outward triangles), optionally turned about the y axis."""
    theta = np.linspace(np.pi / 2, -np.pi / 2, rows)
    phi = np.linspace(-np.pi, np.pi, cols, endpoint=False)
    T, P = np.meshgrid(theta, phi, indexing="ij")
    p = np.stack([np.cos(T) * np.sin(P), np.sin(T), np.cos(T) * np.cos(P)], -1) * radii
    a = np.radians(rotate_y_deg)
    rot = np.array([[np.cos(a), 0, np.sin(a)], [0, 1, 0], [-np.sin(a), 0, np.cos(a)]])
    return p.reshape(-1, 3) @ rot.T + np.asarray(centre), grid_triangles(rows, cols, wrap=True)


def tube(
    ys: np.ndarray, half_width, half_depth, centre_z, cols: int = 40, phis=None
) -> tuple[np.ndarray, np.ndarray]:
    """A vertical tube of elliptic cross-sections (rows at ``ys``, top first), facing out.

    ``half_width``, ``half_depth`` and ``centre_z`` are arrays over ``ys``; ``phis`` (angles
    from the front, towards +x) gives an open sheet instead of a closed tube.
    """
    wrap = phis is None
    phi = np.linspace(-np.pi, np.pi, cols, endpoint=False) if wrap else np.asarray(phis)
    P, _ = np.meshgrid(phi, ys)
    Y = np.broadcast_to(np.asarray(ys)[:, None], P.shape)
    X = np.asarray(half_width)[:, None] * np.sin(P)
    Z = np.asarray(centre_z)[:, None] + np.asarray(half_depth)[:, None] * np.cos(P)
    return np.stack([X, Y, Z], -1).reshape(-1, 3), grid_triangles(len(ys), len(phi), wrap=wrap)
