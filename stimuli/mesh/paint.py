"""The mesh renderer's paint: per-vertex skin colour, specular strength, shininess and cavity
occlusion of each character, and the eyebrows it paints per pixel.

Notes
-----
Skin colour is painted per vertex from rest positions (brows, lips, blush, hairline) and
darkened in creases by a cavity term from the mesh's Laplacian; what is finer than the mesh
(brows, the hairline, the lids' lash lines, the shirt's collar) is painted per pixel by
:func:`~.shading.shade` from the rest positions and distances kept here.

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
from perceptlab.stimuli.mesh.parts import HAIR, MOUTH, SHIRT, SKIN, TEETH
from perceptlab.stimuli.mesh.raster import vertex_normals

TEETH_OCCLUSION, TEETH_WRAP = 0.9, 0.0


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


def rgb01(rgb) -> np.ndarray:
    """An RGB colour of 0–255 as 0–1."""
    return np.asarray(rgb, dtype=float) / 255.0


def mix(base: np.ndarray, colour, amount: np.ndarray) -> np.ndarray:
    """``base`` (n × 3) moved towards ``colour`` (0–255) by ``amount`` (n)."""
    return base + np.asarray(amount)[:, None] * (rgb01(colour) - base)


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
    col = np.tile(rgb01(look.skin), (n, 1))
    if not look.toon:  # skin is not one flat colour: a fixed, per-character mottle of ±1 %
        seed = int.from_bytes(sh.name.encode()[:4].ljust(4, b"_"), "little")
        col *= 1.0 + 0.012 * np.random.default_rng(seed).standard_normal((n, 1))
    g = lambda cx, cy, s: np.exp(-((x - cx) ** 2 + (y - cy) ** 2) / s**2)  # noqa: E731
    blush = (g(-40, sh.mouth_y + 32, 15) + g(40, sh.mouth_y + 32, 15)) * (0.5 if look.toon else 0.3)
    col = mix(col, look.blush, blush + 0.22 * g(0, sh.nose_tip_y, 8) * (not look.toon))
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
    col = mix(col, look.lips, lips * (bell > 0) * (mesh.side != 0))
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
        col[idx] = rgb01(rgb)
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
        col = mix(col, look.mouth, np.clip(3.0 * inner, 0.0, 1.0))
        occ *= 1.0 - 0.85 * np.clip(1.5 * inner, 0.0, 1.0)
        occ[np.unique(mesh.triangles[mesh.material == MOUTH])] *= 0.45  # the tongue, in shade
        spec *= 1.0 - inner
    wrap = np.zeros(n)
    wrap[np.unique(mesh.triangles[mesh.material == SKIN])] = 0.3
    # Enamel is translucent and hm08's teeth share vertices front and back (normals that
    # turn away at the edges): light wrapped far round keeps them from going grey.
    wrap[teeth] = TEETH_WRAP
    return Paint(col, spec, shin, occ, mesh.rest, wrap, hair_d, rgb01(look.hair))


def brow_density(sh, x: np.ndarray, y: np.ndarray, toon: bool) -> np.ndarray:
    """Eyebrow coverage (0–1) at rest positions: an arch over each eye, thick at the nose end,
    thin at the tail; realistic brows are combed into hairs pointing outwards and up."""
    out = np.zeros(np.shape(x))
    x_all, y_all = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    for sgn in (-1, 1):
        u = (sgn * x_all - (sh.eye_x - 16.0)) / 34.0
        # Outside -0.03 < u < 1.03 the arch's `inside` is exactly 0 and so is its band.
        on = np.flatnonzero((u > -0.03) & (u < 1.03))
        u, x, y = u[on], x_all[on], y_all[on]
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
        out[on] = np.maximum(out[on], band)
    return out


def character_paint(name: str, detail: float = 1.0) -> Paint:
    """The paint of the built-in 3-D character ``name`` (cached)."""
    return _paint(name, detail)
