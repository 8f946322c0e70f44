"""Shading of the mesh renderer: the visible surface's colour at each pixel.

Notes
-----
Skin, hair, mouth, teeth and shirt are lit per vertex (:func:`~.lighting.vertex_light`: their
triangles are a few pixels) with the paint of :mod:`~.paint`, interpolated, and painted per pixel
where the paint is finer than the mesh (brows, the hairline, the lids' lash lines, the shirt's
collar); eyes and lids are shaded by :mod:`~.eye_shading`.

Examples
--------
>>> from perceptlab.stimuli.mesh.characters import character3d
>>> from perceptlab.stimuli.mesh.paint import character_paint
>>> from perceptlab.stimuli.mesh.raster import Camera, rasterize, vertex_normals
>>> from perceptlab.stimuli.mesh.rig import Rig
>>> mesh = Rig.of("photoreal").mesh
>>> cam = Camera.look_at((0, 0, 600), (0, 0, 0), fov_y_deg=30, width=32, height=24)
>>> r = rasterize(*cam.project(mesh.vertices), mesh.triangles, 32, 24)
>>> rgb = shade(mesh, character3d("photoreal").look, character_paint("photoreal"), r,
...             mesh.vertices, vertex_normals(mesh.vertices, mesh.triangles), cam.eye, EyeState())
>>> rgb.shape == (len(r.pix), 3), bool((rgb >= 0).all() and (rgb <= 255).all())
(True, True)
"""

from __future__ import annotations

import numpy as np
from perceptlab.stimuli.mesh.characters import Look
from perceptlab.stimuli.mesh.eye_shading import (
    EyeState,
    eye_angles,
    eye_coordinates,
    eye_terms,
    lid_shadow,
    shade_lids,
)
from perceptlab.stimuli.mesh.geometry import Mesh, _smoothstep
from perceptlab.stimuli.mesh.lighting import vertex_light
from perceptlab.stimuli.mesh.paint import Paint, brow_density, rgb01
from perceptlab.stimuli.mesh.parts import EYE, LID_LOWER, LID_UPPER, SKIN
from perceptlab.stimuli.mesh.raster import Raster

COLLAR_Y = -146.0  # the hm08 heads' neckline at the front's middle (mm from the eye line)
HAIR_BIT, BROW_BIT, LASH_BIT, COLLAR_BIT = 1, 2, 4, 8
SLACK_MM = 1e-2
"""How far past its corners' range a pixel's interpolated value may lie (perspective weights
can be about −1e-9 at a triangle's edge): what a triangle's corners rule out, less this."""


def _painted_triangles(mesh: Mesh, paint: Paint) -> np.ndarray:
    """Per triangle, the per-pixel paints that may reach one of its pixels (``*_BIT`` flags),
    from its corners' rest positions, hairline and lash-line distances (cached on ``paint``).

    A pixel's value is its corners' values weighted by perspective-correct barycentrics, so it
    lies within their range (but for :data:`SLACK_MM`): a triangle whose corners are all below
    the hairline, away from the brows, the lid margins or the collar has no pixel there.
    """
    cached = paint.__dict__.get("_painted")
    if cached is not None and cached[0] is mesh.triangles:
        return cached[1]
    t = mesh.triangles

    def low_high(values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        corners = values[t]
        return corners.min(axis=1), corners.max(axis=1)

    sh, skin = mesh.shape, mesh.material == SKIN
    flags = np.zeros(len(t), np.uint8)
    y_low, y_high = low_high(paint.rest[:, 1])
    if paint.hair_rgb is not None:
        flags[low_high(paint.table[:, 8])[1] > -1.0 - SLACK_MM] |= HAIR_BIT
    # Brows: shade's band |y − brow_y − 2| < 10, and within it where brow_density can be more
    # than 0: the arch's centre line lies 3.09 below to 4.09 above brow_y + 2, its half-width
    # and soft edge add at most brow_height / 2 + 0.9, and each arch spans
    # eye_x − 17.02 < |x| < eye_x + 19.02 (−0.03 < u < 1.03).
    reach = 0.5 * sh.brow_height + 0.9
    y0 = max(sh.brow_y + 2 - 10, sh.brow_y + 2 - 3.09 - reach) - SLACK_MM
    y1 = min(sh.brow_y + 2 + 10, sh.brow_y + 2 + 4.09 + reach) + SLACK_MM
    x_low, x_high = low_high(paint.rest[:, 0])
    x0, x1 = sh.eye_x - 17.02 - SLACK_MM, sh.eye_x + 19.02 + SLACK_MM
    arch = ((x_high > x0) & (x_low < x1)) | ((x_high > -x1) & (x_low < -x0))
    brow = (y_high > y0) & (y_low < y1) & arch
    flags[skin & brow & (low_high(paint.rest[:, 2])[1] > -60 - SLACK_MM)] |= BROW_BIT
    if mesh.lash is not None:
        flags[low_high(mesh.lash[:, 0])[0] < 1.1 + SLACK_MM] |= LASH_BIT
    if sh.targets is not None:
        flags[skin & (y_low < COLLAR_Y + 80.0 + SLACK_MM)] |= COLLAR_BIT
    object.__setattr__(paint, "_painted", (t, flags))
    return flags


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
    eye, lid = mat == EYE, (mat == LID_UPPER) | (mat == LID_LOWER)
    rest = ~(eye | lid)
    whole = len(mat) > 0 and bool(rest.all())  # e.g. the hm08 lids: skin, no eye or lid
    out = None if whole else np.empty((len(mat), 3))
    if rest.any():  # lit per vertex (the triangles are a few pixels), painted per pixel
        r = raster if whole else raster.subset(rest)
        tris = mesh.triangles
        mask = np.zeros(len(vertices), bool)
        for corner, _ in r.corners(tris):
            mask[corner] = True
        used = np.flatnonzero(mask)
        light, glint = vertex_light(
            look, vertices, normals, camera_eye, used, paint.specular[used],
            paint.shininess[used], paint.wrap[used],
        )  # fmt: skip
        table = np.zeros((len(vertices), 7))
        table[used] = np.column_stack([paint.table[used, :3], light, glint])
        surf = r.interpolate(table, tris)
        albedo = surf[:, :3]
        sh = mesh.shape
        # What is painted per pixel, only at the pixels of triangles it may reach.
        flags = _painted_triangles(mesh, paint)[r.tri]
        if paint.hair_rgb is not None:
            at = np.flatnonzero(flags & HAIR_BIT)
            d = r.interpolate(paint.table[:, 8], tris, at)
            hairy, d = at[d > -1.0], d[d > -1.0]
            hair = _smoothstep(d, -1.0, 2.5)[:, None]
            occ = r.interpolate(paint.table[:, 9], tris, hairy)[:, None]
            albedo[hairy] += hair * (paint.hair_rgb * occ - albedo[hairy])
        at = np.flatnonzero(flags & BROW_BIT)
        y, z = (r.interpolate(paint.rest[:, k], tris, at) for k in (1, 2))
        inside = (np.abs(y - sh.brow_y - 2) < 10) & (z > -60)
        if inside.any():  # brows are painted per pixel: hairs are finer than the mesh
            band = at[inside]
            x = r.interpolate(paint.rest[:, 0], tris, band)
            brow = brow_density(sh, x, y[inside], look.toon)
            strength = 0.95 if look.toon else 0.9
            albedo[band] += (strength * brow)[:, None] * (rgb01(look.brow) - albedo[band])
        if mesh.lash is not None:  # the lash lines at the lids' margins, painted per pixel
            at = np.flatnonzero(flags & LASH_BIT)
            d = r.interpolate(mesh.lash[:, 0], tris, at)
            near, d = at[d < 1.1], d[d < 1.1]
            upper = r.interpolate(mesh.lash[:, 1], tris, near)
            line = upper * (1 - _smoothstep(d, 0.5, 1.1)) + (1 - upper) * 0.55 * (
                1 - _smoothstep(d, 0.15, 0.5)
            )
            albedo[near] += (line * (0.97 if look.toon else 0.92))[:, None] * (
                rgb01(look.lash) - albedo[near]
            )
        if sh.targets is not None:  # the shirt's neckline, per pixel: a round collar
            at = np.flatnonzero(flags & COLLAR_BIT)
            y_r = r.interpolate(paint.rest[:, 1], tris, at)
            low, y_r = at[y_r < COLLAR_Y + 80.0], y_r[y_r < COLLAR_Y + 80.0]
            x_r = r.interpolate(paint.rest[:, 0], tris, low)
            shirt = _smoothstep(COLLAR_Y + 0.006 * x_r * x_r - y_r, -1.0, 1.0)[:, None]
            albedo[low] += shirt * (rgb01(look.shirt) - albedo[low])
        colour = albedo * surf[:, 3:6]
        colour += surf[:, 6:7]
        if out is None:
            out = colour
        else:
            out[rest] = colour
    assert out is not None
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
    np.clip(out, 0.0, 1.0, out=out)
    out *= 255.0
    return out
