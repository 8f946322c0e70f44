"""A character's head mesh: :class:`Mesh`, what the rig and the shader need of any head, and
:func:`head_mesh`, the one entry, which builds it for a built-in 3-D character.

Every character with MakeHuman ``targets`` stands on the vendored hm08 head
(:func:`~.hm08.head.build`); ``mannequin`` is the parametric head built by code
(:func:`~.mannequin.build_head`). Both put the seven smile anchors at the mouth's corners and at
:data:`ANCHOR_OFFSETS` from the mouth's centre.

Examples
--------
>>> mesh = head_mesh("mannequin")
>>> int(mesh.anchors.size), mesh.weights is None  # the parametric lids have no weights
(7, True)
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from perceptlab.stimuli.mesh.characters import Shape3D, shape3d

# The parametric head's builders, imported from here before they had their own module (the
# views clear their caches, the shader uses the smoothstep, the hm08 head the hairline).
from perceptlab.stimuli.mesh.mannequin import _profiles as _profiles
from perceptlab.stimuli.mesh.mannequin import _smoothstep as _smoothstep
from perceptlab.stimuli.mesh.mannequin import build_head as build_head
from perceptlab.stimuli.mesh.mannequin import hairline as hairline
from perceptlab.stimuli.mesh.parts import Eye

ANCHOR_OFFSETS = {  # (dx, dy) from the mouth centre, in mouth half-widths; corners are exact
    "lip_upper": (0.0, 0.15),
    "lip_lower": (0.0, -0.2),
    "cheek_r": (-1.55, 1.05),
    "cheek_l": (1.55, 1.05),
    "chin": (0.0, -1.45),
}


@dataclass
class Mesh:
    """A character's mesh at rest and what the rig and the shader need to know about it."""

    vertices: np.ndarray  # (n, 3) rest positions, mm
    triangles: np.ndarray  # (t, 3)
    material: np.ndarray  # (t,) material codes of mesh_parts
    rest: np.ndarray  # (n, 3) texture coordinates: rest position, or eye-local position
    uv: np.ndarray  # (n, 2) skin: (φ, hair signed distance mm); lids: (u, s)
    groups: dict[str, np.ndarray]  # named vertex index sets
    eyes: tuple[Eye, Eye]
    anchors: np.ndarray  # (7,) skin vertices of the smile markers, SMILE_VERTICES order
    side: np.ndarray  # (n,) +1 above the mouth line, −1 below (the lower lip's side)
    shape: Shape3D
    weights: dict[str, np.ndarray] | None = None  # hm08 heads: lid and neck weights per vertex
    pivots: tuple[np.ndarray, np.ndarray] | None = None  # hm08 heads: upper, lower neck joints
    close_deg: tuple[float, float] = (0.0, 0.0)  # hm08 heads: each upper lid's closing turn
    interior: np.ndarray | None = None  # hm08 heads: (n,) darkness of the mouth bag, 0–1
    lash: np.ndarray | None = None  # hm08 heads: (n, 2) mm from the eye opening, upper lid?


def head_mesh(name: str, detail: float = 1.0) -> Mesh:
    """The mesh of the built-in 3-D character ``name``: the hm08 head (:mod:`~.hm08.head`)
    for every character with ``targets``, the parametric head (:mod:`~.mannequin`) for
    ``mannequin``."""
    sh = shape3d(name)
    if sh.targets is not None:
        return _hm08_head(sh)
    return build_head(sh, detail)


@lru_cache(maxsize=8)
def _hm08_head(sh: Shape3D) -> Mesh:
    from perceptlab.stimuli.mesh.hm08.head import build

    return build(sh)
