"""A character's rest shape on the hm08 head: MakeHuman targets, then the cartoons' stylisation.

A character is the base mesh plus a weighted sum of MakeHuman targets (``Shape3D.targets``:
sex and ethnicity at age 25, head and face shape), then, for the cartoons, a smooth scaling of
each eye's surroundings about its centre (``eye_scale``) and of the cranium (``cranium``), and
a Taubin smoothing of the skin away from the eyes.
"""

from __future__ import annotations

import numpy as np
from perceptlab.stimuli.mesh.hm08 import EYE_L, EYE_R, SKIN, load


def smoothstep(x, lo: float, hi: float) -> np.ndarray:
    """0 below ``lo``, 1 above ``hi``, the cubic ``3 t² − 2 t³`` between."""
    t = np.clip((np.asarray(x, dtype=float) - lo) / (hi - lo), 0.0, 1.0)
    return t * t * (3 - 2 * t)


def smooth(v: np.ndarray, tris: np.ndarray, keep: np.ndarray, rounds: int) -> np.ndarray:
    """Taubin smoothing (λ 0.5, μ −0.53) of ``v``, each vertex moved by ``1 − keep`` of it:
    the cartoons' simplified surfaces, without the shrinking of plain Laplacian smoothing."""
    n = len(v)
    count = np.zeros(n)
    for a in range(3):
        count += 2 * np.bincount(tris[:, a], minlength=n)
    free = (1.0 - keep)[:, None]
    for _ in range(rounds):
        for factor in (0.5, -0.53):
            total = np.zeros_like(v)
            for a, b in ((0, 1), (1, 2), (2, 0), (1, 0), (2, 1), (0, 2)):
                for k in range(3):
                    total[:, k] += np.bincount(tris[:, a], v[tris[:, b], k], minlength=n)
            lap = total / np.maximum(count, 1)[:, None] - v
            v = v + factor * free * lap
    return v


def shaped(
    targets: tuple[tuple[str, float], ...], eye_scale: float, cranium: float, rounds: int = 0
) -> np.ndarray:
    """Rest vertices (mm) of the crop with ``targets`` applied and the cartoon's stylisation."""
    head = load()
    v = head.vertices.copy()
    for name, weight in targets:  # a fixed order: the same sum, bit for bit, every run
        v += weight * head.targets[name]
    # Sex and build targets move the whole body (height): the eyes go back to the origin's
    # frame (their centres at y = 0, their fronts at z = 0), as at rest.
    centre = 0.5 * (head.helper_centre(EYE_R, v) + head.helper_centre(EYE_L, v))
    v -= centre * np.array([0.0, 1.0, 1.0]) - np.array([0.0, 0.0, head.eye_centres[0][2]])
    if cranium != 1.0:  # the skull above the brows grows about a point inside it
        up = smoothstep(v[:, 1], 5.0, 60.0)
        v += (up * (cranium - 1.0))[:, None] * (v - np.array([0.0, 5.0, -85.0]))
    if eye_scale != 1.0:
        for kind in (EYE_R, EYE_L):
            c = head.helper_centre(kind, v)
            r = np.linalg.norm(v - c, axis=1)
            f = 1.0 - smoothstep(r, 20.0, 38.0)
            v += (v - c) * ((eye_scale - 1.0) * f)[:, None]
    if rounds:  # a cartoon's skin is smooth; around the eyes it keeps its shape
        keep = np.zeros(len(v))
        for kind in (EYE_R, EYE_L):
            r = np.linalg.norm(v - head.helper_centre(kind, v), axis=1)
            keep = np.maximum(keep, 1.0 - smoothstep(r, 18.0 * eye_scale, 26.0 * eye_scale))
        skin = head.triangles[head.kind == SKIN]
        v = smooth(v, skin, keep, rounds)
    return v
