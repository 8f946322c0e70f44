"""Shading of the mesh renderer: skin albedo, eyes, lids, lights, Phong and toon styles.

Notes
-----
Lights are fixed in the world (the head turns under them): a warm key light from the upper
left, a cool fill from the right, a rim light from behind and a hemispherical ambient term.
Realistic characters use wrapped Lambert diffuse ``max(0, (n·l + k)/(1 + k))`` (``k`` = 0.3,
the soft terminator of skin, the wrapped part reddened like light scattered under the skin) plus
Blinn–Phong specular ``s (n·h)^e``; cartoon characters use
three diffuse bands and hard highlights. Skin colour is painted per vertex from rest positions
(brows, lips, blush, hairline) and darkened in creases by a cavity term from the mesh's
Laplacian; eyes (iris, pupil, limbus) and lids (lash line) are painted per pixel, and the upper
lid shades the eyeball just below its margin, wherever the margin is.

Examples
--------
>>> from perceptlab.stimuli.mesh.geometry import head_mesh
>>> from perceptlab.stimuli.mesh.characters import character3d
>>> paint = skin_paint(head_mesh("photoreal"), character3d("photoreal").look)
>>> paint.albedo.shape[1]
3
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from perceptlab.stimuli.mesh.characters import Look, character3d
from perceptlab.stimuli.mesh.geometry import Mesh, _smoothstep, head_mesh
from perceptlab.stimuli.mesh.parts import (
    EYE,
    HAIR,
    LID_LOWER,
    LID_UPPER,
    MOUTH,
    SHIRT,
    SKIN,
    TEETH,
    UPPER_SHELL_MM,
    lid_margins,
)
from perceptlab.stimuli.mesh.raster import Raster, vertex_normals


def _unit(v) -> np.ndarray:
    v = np.asarray(v, dtype=float)
    return v / np.linalg.norm(v)


LIGHTS = (
    (_unit((-0.45, 0.55, 0.72)), np.array([1.0, 0.95, 0.88]) * 0.88),
    (_unit((0.75, 0.05, 0.6)), np.array([0.72, 0.8, 0.95]) * 0.3),
    (_unit((0.3, 0.5, -0.8)), np.array([0.9, 0.9, 1.0]) * 0.22),
)
SKY, GROUND = np.array([0.26, 0.27, 0.3]), np.array([0.14, 0.12, 0.11])
COLLAR_Y = -146.0  # the hm08 heads' neckline at the front's middle (mm from the eye line)
TEETH_OCCLUSION, TEETH_WRAP = 0.9, 0.0
SCATTER = np.array([1.0, 0.62, 0.5])  # colour of the wrapped (sub-surface) part of skin light


@dataclass(frozen=True)
class Paint:
    """Per-vertex colour (0–1), specular strength, shininess and cavity occlusion."""

    albedo: np.ndarray
    specular: np.ndarray
    shininess: np.ndarray
    occlusion: np.ndarray

    rest: np.ndarray | None = None  # rest positions, for what is painted per pixel
    wrap: np.ndarray | None = None  # diffuse wrap per vertex: soft on skin, none elsewhere
    hair: np.ndarray | None = None  # skin's signed distance above the hairline (mm), per pixel
    hair_rgb: np.ndarray | None = None

    @property
    def table(self) -> np.ndarray:
        """``(n, 10)``: occluded albedo, specular strength, shininess, rest position, hair
        distance, occlusion."""
        cache = self.__dict__.get("_table")
        if cache is None:
            occluded = self.albedo * self.occlusion[:, None]
            hair = np.full(len(self.albedo), -1e3) if self.hair is None else self.hair
            cache = np.column_stack(
                [occluded, self.specular, self.shininess, self.rest, hair, self.occlusion]
            )
            object.__setattr__(self, "_table", cache)
        return cache


def _dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise dot products of two (n, 3) arrays (faster than a strided sum)."""
    return a[:, 0] * b[:, 0] + a[:, 1] * b[:, 1] + a[:, 2] * b[:, 2]


def _c(rgb) -> np.ndarray:
    return np.asarray(rgb, dtype=float) / 255.0


def _mix(base: np.ndarray, colour, amount: np.ndarray) -> np.ndarray:
    return base + np.asarray(amount)[:, None] * (_c(colour) - base)


def _cavity(mesh: Mesh) -> np.ndarray:
    """1 on open surfaces, less in creases: the uniform Laplacian along the normal."""
    v, t = mesh.vertices, mesh.triangles
    n = vertex_normals(v, t)
    total, count = np.zeros_like(v), np.zeros(len(v))
    for a, b in ((0, 1), (1, 2), (2, 0), (1, 0), (2, 1), (0, 2)):
        for k in range(3):
            total[:, k] += np.bincount(t[:, a], v[t[:, b], k], minlength=len(v))
        count += np.bincount(t[:, a], minlength=len(v))
    lap = total / np.maximum(count, 1)[:, None] - v
    return 1.0 - np.clip((lap * n).sum(axis=1) * 0.2, 0.0, 0.3)


@lru_cache(maxsize=16)
def _paint(name: str, detail: float) -> Paint:
    c = character3d(name)
    return skin_paint(head_mesh(name, detail), c.look)


def skin_paint(mesh: Mesh, look: Look) -> Paint:
    """Per-vertex paint of a character: skin, brows, lips, blush, hair, mouth, shirt."""
    sh = mesh.shape
    x, y, _ = mesh.rest.T
    n = len(x)
    col = np.tile(_c(look.skin), (n, 1))
    if not look.toon:  # skin is not one flat colour: a fixed, per-character mottle of ±1 %
        seed = int.from_bytes(sh.name.encode()[:4].ljust(4, b"_"), "little")
        col *= 1.0 + 0.012 * np.random.default_rng(seed).standard_normal((n, 1))
    g = lambda cx, cy, s: np.exp(-((x - cx) ** 2 + (y - cy) ** 2) / s**2)  # noqa: E731
    blush = (g(-40, sh.mouth_y + 32, 15) + g(40, sh.mouth_y + 32, 15)) * (0.5 if look.toon else 0.3)
    col = _mix(col, look.blush, blush + 0.22 * g(0, sh.nose_tip_y, 8) * (not look.toon))
    mw = sh.mouth_half_width
    hm08 = sh.mouth_line is not None
    if hm08:  # the paint ends just inside the corners' anchors (the skin the corners move)
        mw = 0.96 * float(np.abs(mesh.rest[mesh.anchors[:2], 0]).mean())
    bell = np.clip(1 - (x / mw) ** 2, 0, 1)
    # The lips' seam: a line through the hm08 head's seam, the mouth's height on the others.
    seam = sh.mouth_y if sh.mouth_line is None else np.interp(x, *map(np.asarray, sh.mouth_line))
    dt = y - seam
    # Vermilion heights: a Cupid's bow on top, tapering to about 1.5 mm at the commissures.
    taper = bell**0.35 * (sh.lip_fullness / 7.0)
    top = (6.0 - 1.4 * np.exp(-((x / 3.0) ** 2))) * taper
    bottom = 8.0 * taper
    lips = np.where(dt >= 0, _smoothstep(top - dt, -0.5, 0.6), _smoothstep(bottom + dt, -0.5, 0.8))
    col = _mix(col, look.lips, lips * (bell > 0) * (mesh.side != 0))
    # The hairline is painted per pixel (shade): mixed per vertex, a row of the grid apart, its
    # edge would follow the triangles in steps. Lighting still takes the hair's per vertex.
    on_skin = mesh.side != 0
    hair_d = np.where(on_skin, mesh.uv[:, 1], -1e3)
    hair = _smoothstep(hair_d, -1.0, 2.5)
    spec = np.where(lips > 0.5, look.specular * 1.8, look.specular) * (1 - 0.5 * hair)
    shin = np.where(lips > 0.5, 60.0, look.shininess)
    shin = np.where(hair > 0.5, 12.0, shin)
    colours = {MOUTH: look.mouth, TEETH: look.teeth, HAIR: look.hair, SHIRT: look.shirt}
    for material, rgb in colours.items():
        idx = np.unique(mesh.triangles[mesh.material == material])
        col[idx] = _c(rgb)
        spec[idx] = {TEETH: 0.35, HAIR: 0.1}.get(material, 0.05)
        shin[idx] = 12.0 if material == HAIR else 40.0
    occ = _cavity(mesh)
    if look.toon:  # a cartoon's creases are not shaded
        occ = np.maximum(occ, 0.97)
    teeth = np.unique(mesh.triangles[mesh.material == TEETH])
    # Teeth are small and curved (the cavity term would grey them); they darken towards the
    # back of the mouth (the dark corridor beside the smile), the lower ones in the lips' shade.
    back = np.clip(np.abs(x[teeth]) / sh.mouth_half_width, 0.0, 1.0) ** 2
    lower = np.isin(teeth, mesh.groups.get("jaw", ()))
    occ[teeth] = TEETH_OCCLUSION * (1.0 - 0.6 * back) * np.where(lower, 0.6, 1.0)
    if mesh.interior is not None:  # the hm08 mouth bag: dark, darker deeper, not shiny
        inner = mesh.interior
        col = _mix(col, look.mouth, np.clip(3.0 * inner, 0.0, 1.0))
        occ *= 1.0 - 0.85 * np.clip(1.5 * inner, 0.0, 1.0)
        occ[np.unique(mesh.triangles[mesh.material == MOUTH])] *= 0.45  # the tongue, in shade
        spec *= 1.0 - inner
    wrap = np.zeros(n)
    wrap[np.unique(mesh.triangles[mesh.material == SKIN])] = 0.3
    # Enamel is translucent and hm08's teeth share vertices front and back (normals that
    # turn away at the edges): light wrapped far round keeps them from going grey.
    wrap[teeth] = TEETH_WRAP
    return Paint(col, spec, shin, occ, mesh.rest, wrap, hair_d, _c(look.hair))


def brow_density(sh, x: np.ndarray, y: np.ndarray, toon: bool) -> np.ndarray:
    """Eyebrow coverage (0–1) at rest positions: an arch over each eye, thick at the nose end,
    thin at the tail; realistic brows are combed into hairs pointing outwards and up."""
    out = np.zeros(np.shape(x))
    for sgn in (-1, 1):
        u = (sgn * x - (sh.eye_x - 16.0)) / 34.0
        uc = np.clip(u, 0, 1)
        yb = sh.brow_y + 2.0 + 4.0 * np.sin(np.pi * uc**0.8) - 3.0 * u
        half = 0.5 * sh.brow_height * (1.0 - 0.55 * uc)
        inside = _smoothstep(u, -0.03, 0.06) * (1 - _smoothstep(u, 0.9, 1.02))
        soft = 0.3 if toon else 0.9
        band = _smoothstep(half - np.abs(y - yb), -soft, soft) * inside
        if not toon:
            angle = 0.9 - 1.1 * uc  # the hairs' direction turns from up to outwards
            along = (sgn * x) * np.sin(angle) - y * np.cos(angle)
            band *= 0.84 + 0.16 * np.sin(2 * np.pi * along / 1.3)
        out = np.maximum(out, band)
    return out


def character_paint(name: str, detail: float = 1.0) -> Paint:
    """The paint of the built-in 3-D character ``name`` (cached)."""
    return _paint(name, detail)


def _eye_albedo(mesh: Mesh, look: Look, local: np.ndarray) -> np.ndarray:
    sh = mesh.shape
    perp = np.hypot(local[:, 0], local[:, 1])
    front = local[:, 2] > 0
    ang = np.arctan2(local[:, 1], local[:, 0])
    col = np.tile(_c(look.sclera), (len(perp), 1))
    col *= (1.0 - 0.22 * (perp / sh.eye_radius) ** 3)[:, None]
    ri = perp / sh.iris_radius
    iris = _c(look.iris) * (0.7 + 0.35 * ri + 0.08 * np.sin(37 * ang) * (not look.toon))[:, None]
    iris *= np.where(ri > 0.86, 0.55, 1.0)[:, None] if not look.toon else 1.0
    col = np.where((front & (ri < 1.0))[:, None], iris, col)
    col = np.where((front & (perp < sh.pupil_radius))[:, None], _c(look.pupil), col)
    return col


def _lid_albedo(look: Look, uv: np.ndarray, upper: np.ndarray) -> np.ndarray:
    s = uv[:, 1]
    col = np.tile(_c(look.skin) * np.array([0.99, 0.95, 0.94]), (len(s), 1))
    lash = np.where(upper, 1 - _smoothstep(s, 0.05, 0.1), 0.6 * (1 - _smoothstep(s, 0.02, 0.06)))
    return _mix(col, look.lash, lash * (1.0 if look.toon else 0.95))


@dataclass(frozen=True)
class EyeState:
    """The lids' channel values, for the shadow the upper lid casts on the eyeball."""

    blink: float = 0.0
    lower_dy: float = 0.0
    lower_dx: float = 0.0


def _light(
    look: Look, N: np.ndarray, V: np.ndarray, albedo: np.ndarray, spec, shin, wrap
) -> tuple[np.ndarray, np.ndarray]:
    """(albedo × diffuse light, specular light) at each pixel, 0–1."""
    diffuse = np.zeros_like(N)
    highlight = np.zeros(len(N))
    for direction, colour in LIGHTS:
        nl = N @ direction
        if look.toon:  # two soft-edged bands
            d = 0.62 + 0.2 * _smoothstep(nl, 0.0, 0.08) + 0.18 * _smoothstep(nl, 0.45, 0.53)
        else:  # light wrapped past the terminator comes back reddened, as through skin
            lam = np.clip(nl, 0.0, 1.0)
            d = np.clip((nl + wrap) / (1 + wrap), 0.0, 1.0)
            d = lam[:, None] + (d - lam)[:, None] * SCATTER
        diffuse += (d if d.ndim == 2 else d[:, None]) * colour
        H = V + direction
        nh = np.clip(_dot(N, H) / np.sqrt(_dot(H, H)), 0.0, 1.0)
        lit = (nl > 0) * colour.mean()
        highlight += (np.where(nh > 0.992, 1.0, 0.0) if look.toon else nh**shin) * lit
    if look.toon:
        return albedo * (0.62 * diffuse + 0.34), highlight[:, None] * np.asarray(spec)[..., None]
    ambient = GROUND + (0.5 + 0.5 * N[:, 1:2]) * (SKY - GROUND)
    return albedo * (diffuse + ambient), (np.asarray(spec) * highlight)[:, None]


def _geometry(raster: Raster, triangles, vertices, normals, eye) -> tuple[np.ndarray, ...]:
    g = raster.interpolate(np.hstack([normals, vertices]), triangles)
    N = g[:, :3] / np.maximum(np.sqrt(_dot(g[:, :3], g[:, :3])), 1e-9)[:, None]
    V = eye - g[:, 3:]
    return N, V / np.sqrt(_dot(V, V))[:, None]


def eye_terms(
    mesh: Mesh, look: Look, raster: Raster, vertices, normals, camera_eye
) -> tuple[np.ndarray, np.ndarray]:
    """Lit albedo and highlight of eyeball pixels, before the lid's shadow (0–1)."""
    N, V = _geometry(raster, mesh.triangles, vertices, normals, camera_eye)
    local = raster.interpolate(mesh.rest, mesh.triangles)
    albedo = _eye_albedo(mesh, look, local)
    return _light(look, N, V, albedo, 0.9, 260.0, 0.0)


def eye_coordinates(mesh: Mesh, raster: Raster) -> tuple[np.ndarray, np.ndarray]:
    """Eyeball pixels' eye-local positions (mm) and which eye (0 right, 1 left) they are on."""
    local = raster.interpolate(mesh.rest, mesh.triangles)
    which = np.rint(raster.interpolate(mesh.uv[:, 0], mesh.triangles)).astype(int)
    return local, which


def shade(
    mesh: Mesh,
    look: Look,
    paint: Paint,
    raster: Raster,
    vertices: np.ndarray,
    normals: np.ndarray,
    camera_eye: np.ndarray,
    state: EyeState,
) -> np.ndarray:
    """Colours (0–255 float, one row per pixel of ``raster``) of the visible surface."""
    mat = mesh.material[raster.tri]
    out = np.empty((len(mat), 3))
    eye, lid = mat == EYE, (mat == LID_UPPER) | (mat == LID_LOWER)
    rest = ~(eye | lid)
    if rest.any():  # lit per vertex (the triangles are a few pixels), painted per pixel
        r = raster.subset(rest)
        mask = np.zeros(len(vertices), bool)
        mask[mesh.triangles[r.tri]] = True
        used = np.flatnonzero(mask)
        n = normals[used] / np.maximum(np.sqrt(_dot(normals[used], normals[used])), 1e-9)[:, None]
        view = camera_eye - vertices[used]
        view /= np.sqrt(_dot(view, view))[:, None]
        light, glint = _light(
            look, n, view, np.ones((len(used), 3)), paint.specular[used],
            paint.shininess[used], paint.wrap[used],
        )  # fmt: skip
        lash = np.zeros((len(vertices), 2)) if mesh.lash is None else mesh.lash
        table = np.zeros((len(vertices), 14))
        table[used] = np.column_stack(
            [
                paint.table[used, :3], light, glint, paint.rest[used], paint.table[used, 8:10],
                lash[used],
            ]
        )  # fmt: skip
        surf = r.interpolate(table, mesh.triangles)
        albedo = surf[:, :3]
        sh = mesh.shape
        skin = mesh.material[r.tri] == SKIN
        if paint.hair_rgb is not None:
            hairy = np.flatnonzero(surf[:, 10] > -1.0)
            hair = _smoothstep(surf[hairy, 10], -1.0, 2.5)[:, None]
            albedo[hairy] += hair * (paint.hair_rgb * surf[hairy, 11:12] - albedo[hairy])
        band = skin & (np.abs(surf[:, 8] - sh.brow_y - 2) < 10) & (surf[:, 9] > -60)
        if band.any():  # brows are painted per pixel: hairs are finer than the mesh
            brow = brow_density(sh, surf[band, 7], surf[band, 8], look.toon)
            strength = 0.95 if look.toon else 0.9
            albedo[band] += (strength * brow)[:, None] * (_c(look.brow) - albedo[band])
        if mesh.lash is not None:  # the lash lines at the lids' margins, painted per pixel
            near = np.flatnonzero(surf[:, 12] < 1.1)
            upper, d = surf[near, 13], surf[near, 12]
            line = upper * (1 - _smoothstep(d, 0.5, 1.1)) + (1 - upper) * 0.55 * (
                1 - _smoothstep(d, 0.15, 0.5)
            )
            albedo[near] += (line * (0.97 if look.toon else 0.92))[:, None] * (
                _c(look.lash) - albedo[near]
            )
        if sh.targets is not None:  # the shirt's neckline, per pixel: a round collar
            low = np.flatnonzero(skin & (surf[:, 8] < COLLAR_Y + 80.0))
            x_r, y_r = surf[low, 7], surf[low, 8]
            shirt = _smoothstep(COLLAR_Y + 0.006 * x_r * x_r - y_r, -1.0, 1.0)[:, None]
            albedo[low] += shirt * (_c(look.shirt) - albedo[low])
        out[rest] = albedo * surf[:, 3:6] + surf[:, 6:7]
    if eye.any():
        r = raster.subset(eye)
        a, h = eye_terms(mesh, look, r, vertices, normals, camera_eye)
        local, which = eye_coordinates(mesh, r)
        shadow = lid_shadow(mesh, which, *eye_angles(mesh, local, which), state)
        out[eye] = a * shadow[:, None] + h
    if lid.any():
        upper = mesh.material == LID_UPPER
        r = raster.subset(lid)
        out[lid] = shade_lids(
            look, r, mesh.triangles, vertices, normals, mesh.uv, upper, camera_eye
        )
    return np.clip(out, 0.0, 1.0) * 255.0


def shade_lids(
    look: Look,
    raster: Raster,
    triangles: np.ndarray,
    vertices: np.ndarray,
    normals: np.ndarray,
    uv: np.ndarray,
    upper: np.ndarray,
    camera_eye: np.ndarray,
) -> np.ndarray:
    """Colours (0–1) of eyelid pixels: skin with the lash line at the margin.

    The arrays may be the whole mesh's or the lids' alone (``upper`` per triangle). Lids are lit
    per vertex (their triangles are about a millimetre) and painted per pixel.
    """
    mask = np.zeros(len(vertices), bool)
    mask[triangles[raster.tri]] = True
    used = np.flatnonzero(mask)
    n = normals[used] / np.maximum(np.sqrt(_dot(normals[used], normals[used])), 1e-9)[:, None]
    view = camera_eye - vertices[used]
    view /= np.sqrt(_dot(view, view))[:, None]
    white = np.ones((len(used), 3))
    a, h = _light(look, n, view, white, look.specular, look.shininess, 0.3)
    table = np.zeros((len(vertices), 6))
    table[used] = np.column_stack([a, h, uv[used]])
    px = raster.interpolate(table, triangles)
    albedo = _lid_albedo(look, px[:, 4:6], upper[raster.tri])
    return albedo * px[:, :3] + px[:, 3:4]


def eye_angles(mesh: Mesh, local: np.ndarray, which: np.ndarray) -> tuple[np.ndarray, ...]:
    """Eyeball pixels' angles on the lid shell: across (``φ``) and up (``ψ``), radians."""
    phi, psi = np.zeros(len(local)), np.zeros(len(local))
    for k, eye in enumerate(mesh.eyes):
        sel = which == k
        r = eye.radius + UPPER_SHELL_MM
        phi[sel] = np.arcsin(np.clip(local[sel, 0] / (r * eye.stretch(r)), -1, 1))
        psi[sel] = np.arctan2(local[sel, 1], local[sel, 2])
    return phi, psi


def lid_shadow(
    mesh: Mesh, which: np.ndarray, phi: np.ndarray, psi: np.ndarray, state: EyeState
) -> np.ndarray:
    """Darkening of eyeball pixels just under the upper lid's current margin (and over the
    lower one), from their :func:`eye_angles`."""
    out = np.ones(len(phi))
    for k, eye in enumerate(mesh.eyes):
        sel = which == k
        if not sel.any():
            continue
        p, s = phi[sel], psi[sel]
        upper, lower, _ = lid_margins(eye, p, state.blink, state.lower_dy, state.lower_dx)
        below = np.degrees(upper - s)
        shade = 1.0 - 0.45 * (1.0 - _smoothstep(below, 0.0, 9.0)) * (below > -1.0)
        out[sel] = shade * (1.0 - 0.2 * (1.0 - _smoothstep(np.degrees(s - lower), 0.0, 5.0)))
    return out
