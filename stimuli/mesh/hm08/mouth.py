"""The hm08 heads' mouth: the upper teeth's band in place of hm08's placeholder, and which lip
each vertex of the lips' fronts belongs to."""

from __future__ import annotations

import numpy as np
from perceptlab.stimuli.mesh import parts as P


def teeth_band(teeth: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """:func:`~.parts.upper_teeth` where hm08's upper teeth (vertices ``teeth``) are: their
    half-width, the front's depth and arch (a fit of the frontmost vertex per 2 mm of x), and
    the incisal edge of the front ones."""
    x, y, z = teeth.T
    half = float(np.abs(x).max())
    bins = np.floor(np.abs(x) / 2.0).astype(int)
    front = np.array([z[bins == b].max() for b in np.unique(bins)])
    centre = np.array([2.0 * b + 1.0 for b in np.unique(bins)])
    curve, front_z = np.polyfit(centre**2, front, 1)
    edge = float(y[(np.abs(x) < 6.0) & (z > front_z - 4.0)].min())
    return P.upper_teeth(half, edge, float(front_z), float(-curve))


def lip_sides(v, tris, front, side, mouth_y: float, half_width: float) -> np.ndarray:
    """``side`` (+1 upper lip, −1 lower) with each lip's front, between the corners, on one
    side: the majority side of its connected piece of ``front`` skin near the mouth."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    box = (
        front
        & (np.abs(v[:, 0]) < 0.8 * half_width)
        & (np.abs(v[:, 1] - mouth_y) < 12.0)
        & (v[:, 2] > 0.0)
    )
    t = tris[box[tris].all(axis=1)]
    edges = np.concatenate([t[:, [0, 1]], t[:, [1, 2]], t[:, [2, 0]]])
    n = len(v)
    graph = coo_matrix((np.ones(len(edges)), (edges[:, 0], edges[:, 1])), shape=(n, n))
    _, label = connected_components(graph, directed=False)
    idx = np.flatnonzero(box)
    vote = np.bincount(label[idx], side[idx], minlength=label.max() + 1)
    out = side.copy()
    out[idx] = np.where(vote[label[idx]] >= 0, 1.0, -1.0)
    return out
