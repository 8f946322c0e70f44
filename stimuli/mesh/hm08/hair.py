"""The hm08 heads' hair: the scalp above the hairline pushed out into a volume, and long hair's
curtain around the back and sides of the head."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from perceptlab.stimuli.mesh import parts as P
from perceptlab.stimuli.mesh.hm08.shape import smoothstep
from perceptlab.stimuli.mesh.mannequin import hairline  # the parametric head's, shared
from perceptlab.stimuli.mesh.raster import vertex_normals

if TYPE_CHECKING:
    from perceptlab.stimuli.mesh.characters import Shape3D

AXIS_Z = -95.0  # the head's vertical axis (mm), about which the hairline's angle is taken


def scalp(
    v0: np.ndarray, skin_t: np.ndarray, on_skin: np.ndarray, inside: np.ndarray, sh: Shape3D
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Each vertex's angle about the head's vertical axis from the front, its signed height
    above the hairline (mm; −500 off the skin and in the mouth), and the vertices with the
    scalp above the hairline pushed out along its normals by the hair's thickness."""
    phi = np.arctan2(v0[:, 0], v0[:, 2] - AXIS_Z)
    hair_d = np.where(on_skin, v0[:, 1] - hairline(sh, phi), -500.0)
    hair_d[inside] = -500.0
    verts = v0.copy()
    if sh.hair != "none":
        n = vertex_normals(v0, skin_t)
        # Fuller on the crown than over the ears and the nape.
        full_top = 0.45 + 0.55 * smoothstep(v0[:, 1], 10.0, 100.0)
        push = sh.hair_thickness * full_top * smoothstep(hair_d, -2.0, 14.0)
        verts += n * push[:, None]
    return phi, hair_d, verts


def curtain(skin: np.ndarray, thickness: float) -> tuple[np.ndarray, np.ndarray]:
    """Long hair: a sheet around the back and sides of the head from the crown's hair down to
    the shoulders, following the head's width and depth where there is a head (``skin``: the
    skin's vertices)."""
    ys = np.linspace(70.0, -175.0, 34)
    half_w, half_d, centre = [], [], []
    for y in ys:
        band = skin[(np.abs(skin[:, 1] - max(y, -55.0)) < 6.0) & (np.abs(skin[:, 0]) < 95.0)]
        band = band[band[:, 2] > -230.0]
        w = float(np.abs(band[:, 0]).max())
        z0, z1 = float(band[:, 2].min()), -40.0
        half_w.append(w)
        half_d.append(0.5 * (z1 - z0))
        centre.append(0.5 * (z1 + z0))

    # The ears make the widths jagged: a running maximum over 40 mm, then a moving average.
    def even(a: np.ndarray) -> np.ndarray:
        a = np.array([a[max(i - 3, 0) : i + 4].max() for i in range(len(a))])
        return np.convolve(np.pad(a, 3, mode="edge"), np.ones(7) / 7, mode="valid")

    half_w, half_d, centre = even(np.array(half_w)), even(np.array(half_d)), np.array(centre)
    # It starts inside the scalp's hair and falls away from the head below the ears.
    out = smoothstep(-ys, -60.0, 10.0)
    half_w = half_w + 0.5 * thickness + out * (np.maximum(half_w, 80.0) - half_w + 8.0)
    half_d = half_d + 0.5 * thickness + out * (np.maximum(half_d, 72.0) - half_d + 10.0)
    phis = np.radians(np.linspace(62.0, 298.0, 44))
    return P.tube(ys, half_w, half_d, centre, phis=phis)
