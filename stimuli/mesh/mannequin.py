"""The parametric head, ``mannequin``: a mesh built by code from a few dozen numbers, skin with a
split mouth, eyes and lids, mouth interior, ears, neck, torso and hair.

No face mesh or morphable model that a package registry ships fits this use: the ones that are
openly downloadable come with research-only or no-redistribution terms (see the README), so the
head was made here from a few dozen numbers per character. The characters now stand on the
vendored hm08 head (:mod:`~.hm08.head`); this one remains as ``mannequin``.

Notes
-----
The skin is a stack of horizontal superellipse cross-sections (rows at heights ``y``, columns at
angles ``φ`` from the front): ``x = a(y) sgn(sin φ)|sin φ|^{2/p}``,
``z = z_c(y) + r(y) sgn(cos φ)|cos φ|^{2/p}`` with half-width ``a``, front or back radius ``r``
and exponent ``p`` (flatter in front), the profiles being monotone cubic (PCHIP) interpolants
of per-character knots. The face is a relief ``F(x, y)`` added to the front's depth: brow ridge,
nose (dorsum, tip, alae), cheekbones, lips, chin, nasolabial folds and the eye sockets, which
sink the skin behind the eyelid shells so that skin and lids cut each other along the lid
crease. The mouth line is one grid row whose vertices between the two corners are doubled, so
the lips part when the rig moves them apart; rows and columns are spaced for about 1.5–2 mm
triangles on the face.

Examples
--------
>>> from perceptlab.stimuli.mesh.characters import shape3d
>>> mesh = build_head(shape3d("photoreal"))
>>> int(mesh.anchors.size), bool(mesh.vertices[mesh.anchors[0], 0] < 0)  # mouth_r on the right
(7, True)
"""

from __future__ import annotations

from functools import lru_cache
from typing import TYPE_CHECKING

import numpy as np
from perceptlab.stimuli.mesh.characters import Shape3D
from perceptlab.stimuli.mesh.parts import (
    CANTHUS_DEG,
    EYE,
    HAIR,
    LID_LOWER,
    LID_UPPER,
    SHIRT,
    SKIN,
    TEETH,
    UPPER_SHELL_MM,
    Eye,
    ellipsoid,
    eyeball,
    grid_triangles,
    lid_points,
    lid_triangles,
    lid_uv,
    mouth_interior,
    tube,
)
from perceptlab.stimuli.mesh.raster import vertex_normals
from scipy.interpolate import PchipInterpolator

if TYPE_CHECKING:
    from perceptlab.stimuli.mesh.geometry import Mesh

NECK_Z, NECK_HALF_DEPTH = -94.0, 46.0


def _knots(sh: Shape3D) -> tuple[np.ndarray, ...]:
    c, b, m = sh.crown_y, sh.chin_y, sh.mouth_y
    S, C, J, K, N = (
        sh.skull_half_width,
        sh.cheek_half_width,
        sh.jaw_half_width,
        sh.chin_half_width,
        sh.neck_half_width,
    )
    back = sh.head_back_z
    y = np.array([c, c - 12, c - 40, 50, 20, 0, -25, -50, m, b + 15, b, b - 8, b - 16])
    a = [0.5, 0.55 * S, 0.9 * S, S, 0.99 * S, 0.975 * S, C, 0.5 * (C + J), J, 0.5 * (J + K), K]
    a += [0.6 * N, 0.55 * N]
    zf = np.array([-85, -42, -16, -5, -1, 0, -2, -4, -7, -12, -18, -38, -55]) + sh.face_front_z
    zf[0] = -85.0
    zb = [-85, -128, -165, back, back + 2, back + 10, back + 26, back + 44, -140, -142, -140]
    zb += [-136, -132]  # the nape, and a bottom ring inside the neck
    return y[::-1], np.array(a)[::-1], zf[::-1], np.array(zb, float)[::-1]


@lru_cache(maxsize=16)
def _profiles(sh: Shape3D):
    y, a, zf, zb = _knots(sh)
    return PchipInterpolator(y, a), PchipInterpolator(y, zf), PchipInterpolator(y, zb)


def _smoothstep(x, lo, hi):
    t = np.clip((np.asarray(x, float) - lo) / (hi - lo), 0.0, 1.0)
    return t * t * (3 - 2 * t)


def base_front_z(sh: Shape3D, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Depth of the front cross-section at ``(x, y)`` before the facial relief."""
    fa, ff, fb = _profiles(sh)
    a, zf, zb = fa(y), ff(y), fb(y)
    zc = 0.5 * (zf + zb)
    u = np.clip(np.abs(x) / np.maximum(a, 1e-6), 0.0, 1.0)
    p = sh.front_exponent
    return zc + (zf - zc) * (1.0 - u**p) ** (1.0 / p)


def _relief_no_socket(sh: Shape3D, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    ax = np.abs(x)
    g = lambda cx, cy, sx, sy: np.exp(-(((x - cx) / sx) ** 2) - ((y - cy) / sy) ** 2)  # noqa: E731
    # Brow ridges arch over each eye and meet, lower, at the glabella.
    ex, by = sh.eye_x, sh.brow_y
    brow = sh.brow_ridge * (g(-ex, by, 17, 6.5) + g(ex, by, 17, 6.5) + 0.45 * g(0, by - 5, 9, 8))
    # Nose: dorsum rising from the bridge to the tip, a bulb at the tip, alae at its base.
    t = np.clip((0.0 - y) / (0.0 - sh.nose_tip_y), 0.0, 1.0)
    under = _smoothstep(y, sh.nose_tip_y - 11.0, sh.nose_tip_y + 1.0)  # falls off below the tip
    width = 4.8 + 4.2 * t**1.5
    rise = 2.5 + (sh.nose_tip_height - 5.0) * t**1.1
    dorsum = rise * under * np.exp(-((x / width) ** 2))
    dorsum *= 1.0 - _smoothstep(y, -2.0, 8.0)  # fades into the forehead above the bridge
    bulb = (sh.nose_bulb * 0.6) * g(0.0, sh.nose_tip_y + 1.0, sh.nose_bulb, sh.nose_bulb * 0.8)
    alae = 0.45 * sh.nose_tip_height * g(0, sh.nose_tip_y - 2, sh.nose_width, 5.0) * under
    cheeks = sh.cheek_height * (g(-40, -32, 18, 15) + g(40, -32, 18, 15))
    # Lips: bells over the mouth width, the upper one peaking 3.5 mm above the line.
    mw = sh.mouth_half_width
    bell = np.clip(1.0 - (x / mw) ** 2, 0.0, 1.0) ** 1.5
    dt = y - sh.mouth_y
    upper = np.exp(-(((dt - 3.5) / 4.5) ** 2))
    lower = 1.15 * np.exp(-(((dt + 4.5) / 5.0) ** 2))
    lips = sh.lip_fullness * bell * np.where(dt >= 0, upper, lower)
    philtrum = (
        -0.7
        * np.exp(-((x / 3.0) ** 2))
        * g(0, sh.mouth_y + 11, 50, 5)
        * (0.0 if sh.cartoon else 1.0)
    )
    mental = -1.8 * g(0, sh.mouth_y - 15, mw * 0.9, 4.5)
    chin = sh.chin_height * g(0, sh.chin_y + 15, 19, 14)
    # Nasolabial folds: a crease on the line from the ala to beside the mouth corner.
    fold = 0.0
    if sh.nasolabial:
        p0, p1 = (
            np.array([sh.nose_width + 1, sh.nose_tip_y - 2]),
            np.array([mw + 5, sh.mouth_y - 8]),
        )
        d = p1 - p0
        q = np.stack([ax - p0[0], y - p0[1]], -1)
        s = np.clip(q @ d / (d @ d), 0, 1)
        dist = np.linalg.norm(q - s[..., None] * d, axis=-1)
        side = np.sign(q @ np.array([d[1], -d[0]]))  # + on the cheek side
        env = np.sin(np.pi * s)
        fold = (
            sh.nasolabial
            * env
            * (-np.exp(-((dist / 2.2) ** 2)) + 0.8 * (side > 0) * np.exp(-(((dist - 4) / 4) ** 2)))
        )
    return brow + dorsum + bulb + alae + cheeks + lips + philtrum + mental + chin + fold


def eye_centres(sh: Shape3D) -> tuple[np.ndarray, np.ndarray]:
    """Centres of the right (x < 0) and left eyeballs: ``eye_radius + 3`` behind the skin."""
    out = []
    for x in (-sh.eye_x, sh.eye_x):
        xs, ys = np.array([x]), np.array([0.0])
        skin = base_front_z(sh, xs, ys) + _relief_no_socket(sh, xs, ys)
        out.append(np.array([x, 0.0, float(skin[0]) - sh.eye_radius - 3.0]))
    return out[0], out[1]


def relief(sh: Shape3D, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """The face's relief over the base head (mm towards the camera), sockets included.

    Around each eye the skin is pushed just behind the upper lid's shell (an ellipsoid, see
    :mod:`~.mesh_parts`), so the lids show from their crease to their margins.
    """
    out = _relief_no_socket(sh, x, y)
    base = base_front_z(sh, x, y)
    for centre in eye_centres(sh):
        ex, _, ez = centre
        r = sh.eye_radius + UPPER_SHELL_MM
        k = sh.fissure_half_width / (r * np.sin(np.radians(CANTHUS_DEG)))
        e2 = ((x - ex) / (r * k)) ** 2 + (y / r) ** 2
        shell = ez + r * np.sqrt(np.clip(1.0 - e2, 0.0, None))
        d = np.hypot((x - ex) / (sh.fissure_half_width + 1.5), y / np.where(y > 0, 9.5, 7.5))
        mask = 1.0 - _smoothstep(d, 0.65, 1.35)
        out = out - mask * np.maximum(0.0, base + out - shell + 3.5)
    return out


def skin_z(sh: Shape3D, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Rest depth of the front skin at ``(x, y)``."""
    return base_front_z(sh, x, y) + relief(sh, x, y)


def _spaced(lo: float, hi: float, step_at, n_fine: int = 4000) -> np.ndarray:
    """Values from ``lo`` to ``hi`` whose spacing follows ``step_at`` (a function of position)."""
    t = np.linspace(lo, hi, n_fine)
    s = np.concatenate([[0.0], np.cumsum(np.abs(np.diff(t)) / step_at(0.5 * (t[1:] + t[:-1])))])
    n = max(int(round(s[-1])), 2)
    return np.interp(np.linspace(0, s[-1], n + 1), s, t)


def _rows(sh: Shape3D, detail: float) -> np.ndarray:
    def step(y):
        fine = (np.abs(y) < 14) | (np.abs(y - sh.mouth_y) < 12)
        return detail * np.where(fine, 1.4, np.where(y > 45, 2.0 + (y - 45) / 25.0, 2.0))

    ys = _spaced(sh.crown_y, sh.chin_y - 16, step)
    ys[np.argmin(np.abs(ys - sh.mouth_y))] = sh.mouth_y  # the mouth line is a row
    return ys


def _columns(sh: Shape3D, detail: float) -> tuple[np.ndarray, float]:
    fa, *_ = _profiles(sh)
    p = sh.front_exponent
    a_m = float(fa(sh.mouth_y))
    phi_c = float(np.arcsin((sh.mouth_half_width / a_m) ** (p / 2)))
    half = _spaced(0.0, np.pi, lambda f: detail * np.where(f < np.radians(95), 0.024, 0.09))
    half[np.argmin(np.abs(half - phi_c))] = phi_c
    return np.concatenate([-half[::-1][:-1], half[:-1]]), phi_c


def hairline(sh: Shape3D, phi: np.ndarray) -> np.ndarray:
    """Height of the hairline at angle ``phi`` from the front (``-inf``-like without hair)."""
    if sh.hair == "none":
        return np.full_like(phi, 1e4)
    h = sh.hairline_y
    knots = [0, 30, 55, 75, 90, 110, 140, 180]
    values = [h, h - 6, h - 20, 22, 0, -25, -60, -78]
    return np.interp(np.degrees(np.abs(phi)), knots, values)


def _skin(sh: Shape3D, detail: float):
    """Head skin: vertices, triangles, (φ, hair distance), side of the mouth, slit indices."""
    ys, (phis, phi_c) = _rows(sh, detail), _columns(sh, detail)
    fa, ff, fb = _profiles(sh)
    a, zf, zb = fa(ys)[:, None], ff(ys)[:, None], fb(ys)[:, None]
    zc = 0.5 * (zf + zb)
    S, C = np.sin(phis)[None], np.cos(phis)[None]
    p = np.where(C >= 0, sh.front_exponent, 2.0)
    X = a * np.sign(S) * np.abs(S) ** (2 / p)
    Z = zc + np.where(C >= 0, zf - zc, zc - zb) * np.sign(C) * np.abs(C) ** (2 / p)
    Y = np.broadcast_to(ys[:, None], X.shape)
    Z = Z + relief(sh, X, Y) * _smoothstep(C, 0.05, 0.4)
    rows, cols = X.shape
    v = np.stack([X, Y, Z], -1).reshape(-1, 3)
    tris = grid_triangles(rows, cols, wrap=True)
    phi_v = np.broadcast_to(phis[None], X.shape).ravel()
    hair_d = Y.ravel() - hairline(sh, phi_v)
    if sh.hair != "none":  # hair volume: the scalp pushed out along its normal
        n = vertex_normals(v, tris)
        v = v + n * (sh.hair_thickness * _smoothstep(hair_d, -2.0, 12.0))[:, None]
    # Split the mouth row between the corners: the lower lip's triangles get their own copies.
    i_m = int(np.flatnonzero(ys == sh.mouth_y)[0])
    inner = np.flatnonzero(np.abs(phis) < phi_c - 1e-9)
    originals = i_m * cols + inner
    copies = len(v) + np.arange(len(inner))
    remap = np.arange(len(v))
    remap[originals] = copies
    below = (tris // cols).max(axis=1) > i_m  # cells under the mouth row
    tris[below] = remap[tris[below]]
    v = np.concatenate([v, v[originals]])
    uv = np.stack([phi_v, hair_d], -1)
    uv = np.concatenate([uv, uv[originals]])
    side = np.where(np.arange(rows * cols) // cols > i_m, -1.0, 1.0)
    side = np.concatenate([side, -np.ones(len(inner))])
    corners = (i_m * cols + np.flatnonzero(np.isclose(phis, -phi_c))[0],
               i_m * cols + np.flatnonzero(np.isclose(phis, phi_c))[0])  # fmt: skip
    return v, tris, uv, side, corners


def _nearest(v: np.ndarray, mask: np.ndarray, x: float, y: float) -> int:
    d = np.where(mask, (v[:, 0] - x) ** 2 + (v[:, 1] - y) ** 2, np.inf)
    return int(np.argmin(d))


class _Builder:
    """Collects parts into one mesh, keeping each part's vertex range as a group."""

    def __init__(self) -> None:
        self.v, self.t, self.m, self.rest, self.uv = [], [], [], [], []
        self.groups: dict[str, list[np.ndarray]] = {}
        self.n = 0

    def add(self, names, v, t, material, rest=None, uv=None) -> np.ndarray:
        idx = np.arange(self.n, self.n + len(v))
        self.v.append(v)
        self.t.append(t + self.n)
        self.m.append(np.broadcast_to(np.asarray(material, dtype=np.int8), (len(t),)))
        self.rest.append(v if rest is None else rest)
        self.uv.append(np.zeros((len(v), 2)) if uv is None else uv)
        for name in (names,) if isinstance(names, str) else names:
            self.groups.setdefault(name, []).append(idx)
        self.n += len(v)
        return idx


@lru_cache(maxsize=8)
def build_head(sh: Shape3D, detail: float = 1.0) -> Mesh:
    """The whole mesh of a character at rest (cached: meshes are built once per process).

    ``detail`` scales the skin's grid spacing (1: about 1.4 mm at the eyes and mouth, 2 mm
    elsewhere on the face); eyes and lids keep theirs.
    """
    from perceptlab.stimuli.mesh.geometry import ANCHOR_OFFSETS, Mesh  # which imports this

    b = _Builder()
    v, t, uv, side_skin, corners = _skin(sh, detail)
    skin = b.add(("head", "skin"), v, t, SKIN, uv=uv)
    fa, ff, fb = _profiles(sh)
    y_ear = -16.0  # the ear's centre: from brow level to the nose's base
    a_ear = float(fa(y_ear))
    zc_ear = float(0.5 * (ff(y_ear) + fb(y_ear)))
    for sgn in (-1.0, 1.0):
        ev, et = ellipsoid(
            (sgn * (a_ear + 1.0), y_ear, zc_ear - 4.0),
            (5.0, 28.0 * sh.ear_size, 15.0 * sh.ear_size),
            rotate_y_deg=sgn * 20.0,
        )
        b.add("head", ev, et, SKIN, uv=np.tile([0.0, -500.0], (len(ev), 1)))
    right, left = eye_centres(sh)
    eyes = []
    for k, c in enumerate((right, left)):
        target = np.array([0.0, 0.0, 700.0])
        eye = Eye(tuple(c), sh.eye_radius, 1.0 if c[0] < 0 else -1.0, sh.fissure_half_width,
                  sh.upper_open_deg, sh.lower_open_deg, tuple(target - c))  # fmt: skip
        eyes.append(eye)
        ev, et, local = eyeball(eye, sh.iris_radius)
        b.add(("head", f"eyeball{k}"), ev, et, EYE, rest=local, uv=np.tile([k, 0.0], (len(ev), 1)))
        for upper, name, mat in ((True, "u", LID_UPPER), (False, "l", LID_LOWER)):
            lv = lid_points(eye, upper, 0.0).reshape(-1, 3)
            b.add(("head", f"lid{k}{name}"), lv, lid_triangles(upper), mat, uv=lid_uv(upper))
    z_of = lambda x, y: skin_z(sh, x, y)  # noqa: E731
    mv, mt, mm = mouth_interior(sh.mouth_half_width, sh.mouth_y, z_of, jaw=False)
    b.add("head", mv, mt, mm)
    jv, jt, jm = mouth_interior(sh.mouth_half_width, sh.mouth_y, z_of, jaw=True)
    b.add(("head", "jaw"), jv, jt, TEETH)
    nk = sh.neck_half_width
    # The neck: throat about 40 mm behind the chin, its back under the occiput.
    ys = np.linspace(-55.0, -300, 32)  # its top hidden inside the head
    flare = 1.0 + 1.1 * _smoothstep(-ys, 150, 240)
    zc_neck = np.full_like(ys, NECK_Z + sh.face_front_z)
    nv, nt = tube(ys, nk * flare, NECK_HALF_DEPTH * np.minimum(flare, 1.3), zc_neck, cols=56)
    b.add("neck", nv, nt, SKIN, uv=np.tile([0.0, -500.0], (len(nv), 1)))
    tv, tt = ellipsoid((0.0, -330.0, -70.0), (190.0, 120.0, 100.0), rows=20, cols=40)
    b.add("torso", tv, tt, SHIRT)
    if sh.hair == "long":
        # The curtain starts under the hair volume of the scalp (inside it by half the hair's
        # thickness) and leaves it towards the temples, so no edge of it shows at the top.
        hy = np.linspace(75.0, -200.0, 34)
        half = np.maximum(fa(np.clip(hy, sh.chin_y, None)), 0.0) * (hy > sh.chin_y)
        y60 = np.clip(hy, -60, None)
        zc_h = np.where(hy > -60, 0.5 * (ff(y60) + fb(y60)), -80.0)
        inner_d = 0.5 * (ff(y60) - fb(y60))
        out = _smoothstep(-hy, -60.0, -15.0)  # 0 at the top (y 60 mm) … 1 from y 15 mm down
        half = (
            half
            + 0.5 * sh.hair_thickness
            + out * (np.maximum(half, 72.0) - half + 0.5 * sh.hair_thickness + 4.0)
        )
        depth = (
            inner_d
            + 0.5 * sh.hair_thickness
            + out * (np.maximum(inner_d, 70.0) - inner_d + 12.0 - 0.5 * sh.hair_thickness)
        )
        hv, ht = tube(hy, half, depth, zc_h, phis=np.radians(np.linspace(52, 308, 44)))
        b.add("head", hv, ht, HAIR, uv=np.tile([np.pi, 100.0], (len(hv), 1)))
    groups = {k: np.concatenate(vs) for k, vs in b.groups.items()}
    vertices = np.concatenate(b.v)
    side = np.zeros(len(vertices))
    side[skin] = side_skin
    front = np.zeros(len(vertices), bool)
    front[skin] = np.abs(uv[:, 0]) < np.radians(60)
    mx, my, mw = 0.0, sh.mouth_y, sh.mouth_half_width
    anchor = {"mouth_r": skin[corners[0]], "mouth_l": skin[corners[1]]}
    for name, (dx, dy) in ANCHOR_OFFSETS.items():
        mask = front & (
            (side < 0) if name == "lip_lower" else (side > 0) if name == "lip_upper" else True
        )
        anchor[name] = _nearest(vertices, mask, mx + dx * mw, my + dy * mw)
    order = ("mouth_r", "mouth_l", "lip_upper", "lip_lower", "cheek_r", "cheek_l", "chin")
    return Mesh(
        vertices=vertices,
        triangles=np.concatenate(b.t),
        material=np.concatenate(b.m),
        rest=np.concatenate(b.rest),
        uv=np.concatenate(b.uv),
        groups=groups,
        eyes=(eyes[0], eyes[1]),
        anchors=np.array([anchor[k] for k in order]),
        side=side,
        shape=sh,
    )
