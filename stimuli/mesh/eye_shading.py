"""Shading of the eyes and eyelids: the eyeball's iris, pupil and limbus, the lid's lash line,
and the shadow the upper lid casts on the eyeball just below its margin, wherever it is.

Examples
--------
>>> from perceptlab.stimuli.mesh.geometry import head_mesh
>>> mesh = head_mesh("photoreal")
>>> local = np.array([[0.0, 0.0, mesh.eyes[0].radius], [0.0, 0.5 * mesh.eyes[0].radius, 9.0]])
>>> which = np.zeros(2, int)
>>> shadow = lid_shadow(mesh, which, *eye_angles(mesh, local, which), EyeState(0.5))
>>> bool(((shadow > 0) & (shadow <= 1)).all())
True
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from perceptlab.stimuli.mesh.characters import Look
from perceptlab.stimuli.mesh.geometry import Mesh, _smoothstep
from perceptlab.stimuli.mesh.lighting import light, pixel_geometry, vertex_light
from perceptlab.stimuli.mesh.paint import mix, rgb01
from perceptlab.stimuli.mesh.parts import UPPER_SHELL_MM, lid_margins
from perceptlab.stimuli.mesh.raster import Raster


def _eye_albedo(mesh: Mesh, look: Look, local: np.ndarray) -> np.ndarray:
    sh = mesh.shape
    perp = np.hypot(local[:, 0], local[:, 1])
    front = local[:, 2] > 0
    ang = np.arctan2(local[:, 1], local[:, 0])
    col = np.tile(rgb01(look.sclera), (len(perp), 1))
    col *= (1.0 - 0.22 * (perp / sh.eye_radius) ** 3)[:, None]
    ri = perp / sh.iris_radius
    iris = rgb01(look.iris) * (0.7 + 0.35 * ri + 0.08 * np.sin(37 * ang) * (not look.toon))[:, None]
    iris *= np.where(ri > 0.86, 0.55, 1.0)[:, None] if not look.toon else 1.0
    col = np.where((front & (ri < 1.0))[:, None], iris, col)
    col = np.where((front & (perp < sh.pupil_radius))[:, None], rgb01(look.pupil), col)
    return col


def _lid_albedo(look: Look, uv: np.ndarray, upper: np.ndarray) -> np.ndarray:
    s = uv[:, 1]
    col = np.tile(rgb01(look.skin) * np.array([0.99, 0.95, 0.94]), (len(s), 1))
    lash = np.where(upper, 1 - _smoothstep(s, 0.05, 0.1), 0.6 * (1 - _smoothstep(s, 0.02, 0.06)))
    return mix(col, look.lash, lash * (1.0 if look.toon else 0.95))


@dataclass(frozen=True)
class EyeState:
    """The lids' channel values, for the shadow the upper lid casts on the eyeball."""

    blink: float = 0.0
    lower_dy: float = 0.0
    lower_dx: float = 0.0


def eye_terms(
    mesh: Mesh, look: Look, raster: Raster, vertices, normals, camera_eye
) -> tuple[np.ndarray, np.ndarray]:
    """Lit albedo and highlight of eyeball pixels, before the lid's shadow (0–1)."""
    N, V = pixel_geometry(raster, mesh.triangles, vertices, normals, camera_eye)
    local = raster.interpolate(mesh.rest, mesh.triangles)
    albedo = _eye_albedo(mesh, look, local)
    return light(look, N, V, albedo, 0.9, 260.0, 0.0)


def eye_coordinates(mesh: Mesh, raster: Raster) -> tuple[np.ndarray, np.ndarray]:
    """Eyeball pixels' eye-local positions (mm) and which eye (0 right, 1 left) they are on."""
    local = raster.interpolate(mesh.rest, mesh.triangles)
    which = np.rint(raster.interpolate(mesh.uv[:, 0], mesh.triangles)).astype(int)
    return local, which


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
    a, h = vertex_light(
        look, vertices, normals, camera_eye, used, look.specular, look.shininess, 0.3
    )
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
