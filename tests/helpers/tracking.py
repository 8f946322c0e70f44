"""Following a point of a rendered clip through its frames by the look of its neighbourhood.

A point's ``(2 r + 1)``-pixel square patch of the first frame (the neutral one) is looked for in
each later frame by the least sum of squared differences (SSD) over whole-pixel shifts, then
refined to sub-pixel by a parabola through the neighbouring sums along each axis. The frames
alone give the displacement: where the patch starts is only where to look.

Examples
--------
>>> import numpy as np
>>> yy, xx = np.mgrid[0:40, 0:40]
>>> blob = lambda x, y: np.exp(-((xx - x) ** 2 + (yy - y) ** 2) / 18.0)
>>> [round(float(d), 1) for d in track_patch(blob(20, 20), blob(22.4, 18.7), 20, 20)]
[2.4, -1.3]
"""

from __future__ import annotations

import numpy as np


def _vertex(a: float, b: float, c: float) -> float:
    """Where the parabola through ``(-1, a), (0, b), (1, c)`` has its lowest point (0 when it
    has none: the minimum is flat or at the search's edge)."""
    bend = a - 2 * b + c
    return 0.0 if bend <= 0 else 0.5 * (a - c) / bend


def track_patch(
    first: np.ndarray,
    frame: np.ndarray,
    cx: float,
    cy: float,
    radius: int = 5,
    search: int = 7,
    start: tuple[int, int] = (0, 0),
) -> np.ndarray:
    """(dx, dy) pixels of the patch of ``first`` (a grey image) centred at ``(cx, cy)`` in
    ``frame``: the least-SSD whole-pixel shift within ``search`` of ``start``, refined to
    sub-pixel (the module's docstring)."""
    r, s = radius, search
    x, y = int(round(cx)), int(round(cy))
    patch = first[y - r : y + r + 1, x - r : x + r + 1]
    x, y = x + start[0], y + start[1]
    ssd = np.empty((2 * s + 1, 2 * s + 1))
    for j in range(-s, s + 1):
        for i in range(-s, s + 1):
            moved = frame[y + j - r : y + j + r + 1, x + i - r : x + i + r + 1]
            ssd[j + s, i + s] = ((moved - patch) ** 2).sum()
    jy, ix = np.unravel_index(int(np.argmin(ssd)), ssd.shape)
    oy = _vertex(*ssd[jy - 1 : jy + 2, ix]) if 0 < jy < 2 * s else 0.0
    ox = _vertex(*ssd[jy, ix - 1 : ix + 2]) if 0 < ix < 2 * s else 0.0
    return np.array([start[0] + ix - s + ox, start[1] + jy - s + oy])


def follow_patch(
    frames: np.ndarray, cx: float, cy: float, radius: int = 5, search: int = 4
) -> np.ndarray:
    """(n, 2) displacements (pixels) of the first frame's patch at ``(cx, cy)`` through
    ``frames`` (grey): each frame searched around the previous frame's whole-pixel
    displacement, so a point may travel further than ``search`` over the clip; the patch is
    always the first frame's, so errors do not add up from frame to frame."""
    out = np.zeros((len(frames), 2))
    start = (0, 0)
    for k, frame in enumerate(frames):
        out[k] = track_patch(frames[0], frame, cx, cy, radius, search, start)
        start = (int(round(out[k, 0])), int(round(out[k, 1])))
    return out
