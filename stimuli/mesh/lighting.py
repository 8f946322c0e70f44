"""The mesh renderer's lights and its Phong and toon lighting, per vertex or per pixel.

Notes
-----
Lights are fixed in the world (the head turns under them): a warm key light from the upper
left, a cool fill from the right, a rim light from behind and a hemispherical ambient term.
Realistic characters use wrapped Lambert diffuse ``max(0, (n·l + k)/(1 + k))`` (``k`` = 0.3,
the soft terminator of skin, the wrapped part reddened like light scattered under the skin) plus
Blinn–Phong specular ``s (n·h)^e``; cartoon characters use three diffuse bands and hard
highlights.

Examples
--------
>>> from perceptlab.stimuli.mesh.characters import character3d
>>> n = np.array([[0.0, 0.0, 1.0]])
>>> lit, glint = light(character3d("photoreal").look, n, n, np.ones((1, 3)), 0.2, 30.0, 0.3)
>>> lit.shape, glint.shape
((1, 3), (1, 1))
"""

from __future__ import annotations

import numpy as np
from perceptlab.stimuli.mesh.characters import Look
from perceptlab.stimuli.mesh.geometry import _smoothstep
from perceptlab.stimuli.mesh.raster import Raster


def _unit(v) -> np.ndarray:
    v = np.asarray(v, dtype=float)
    return v / np.linalg.norm(v)


LIGHTS = (
    (_unit((-0.45, 0.55, 0.72)), np.array([1.0, 0.95, 0.88]) * 0.88),
    (_unit((0.75, 0.05, 0.6)), np.array([0.72, 0.8, 0.95]) * 0.3),
    (_unit((0.3, 0.5, -0.8)), np.array([0.9, 0.9, 1.0]) * 0.22),
)
SKY, GROUND = np.array([0.26, 0.27, 0.3]), np.array([0.14, 0.12, 0.11])
SCATTER = np.array([1.0, 0.62, 0.5])  # colour of the wrapped (sub-surface) part of skin light


def dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise dot products of two (n, 3) arrays (faster than a strided sum)."""
    return a[:, 0] * b[:, 0] + a[:, 1] * b[:, 1] + a[:, 2] * b[:, 2]


def light(
    look: Look, N: np.ndarray, V: np.ndarray, albedo: np.ndarray, spec, shin, wrap
) -> tuple[np.ndarray, np.ndarray]:
    """(albedo × diffuse light, specular light) at each row (unit normals ``N``, unit view
    directions ``V``), 0–1."""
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
        nh = np.clip(dot(N, H) / np.sqrt(dot(H, H)), 0.0, 1.0)
        lit = (nl > 0) * colour.mean()
        highlight += (np.where(nh > 0.992, 1.0, 0.0) if look.toon else nh**shin) * lit
    if look.toon:
        return albedo * (0.62 * diffuse + 0.34), highlight[:, None] * np.asarray(spec)[..., None]
    ambient = GROUND + (0.5 + 0.5 * N[:, 1:2]) * (SKY - GROUND)
    return albedo * (diffuse + ambient), (np.asarray(spec) * highlight)[:, None]


def vertex_light(
    look: Look,
    vertices: np.ndarray,
    normals: np.ndarray,
    camera_eye: np.ndarray,
    used: np.ndarray,
    spec,
    shin,
    wrap,
) -> tuple[np.ndarray, np.ndarray]:
    """:func:`light` of white at the vertices ``used`` (what triangles of a few pixels are lit
    with, then interpolated)."""
    n = normals[used] / np.maximum(np.sqrt(dot(normals[used], normals[used])), 1e-9)[:, None]
    view = camera_eye - vertices[used]
    view /= np.sqrt(dot(view, view))[:, None]
    return light(look, n, view, np.ones((len(used), 3)), spec, shin, wrap)


def pixel_geometry(
    raster: Raster, triangles, vertices, normals, eye
) -> tuple[np.ndarray, np.ndarray]:
    """Unit normals and unit view directions at the pixels of ``raster``."""
    g = raster.interpolate(np.hstack([normals, vertices]), triangles)
    N = g[:, :3] / np.maximum(np.sqrt(dot(g[:, :3], g[:, :3])), 1e-9)[:, None]
    V = eye - g[:, 3:]
    return N, V / np.sqrt(dot(V, V))[:, None]
