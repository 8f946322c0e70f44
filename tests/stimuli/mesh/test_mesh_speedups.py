"""The mesh renderer's shortcuts give the very results of the plain computations they replace.

Each shortcut (row spans instead of whole boxes in the rasterizer, interpolation in place, the
blink view's lid triangles a state leaves at rest drawn once) is compared, array for array and
byte for byte, with the straightforward computation written out here.
"""

from __future__ import annotations

import numpy as np
import pytest
from perceptlab.stimuli.mesh import raster
from perceptlab.stimuli.mesh.raster import Raster, rasterize
from perceptlab.stimuli.mesh.views import MeshEyes


def _box_scan(sel, coef, x0, y0, bw, bh):
    """Every pixel of each triangle's box tested (the rasterizer before row spans)."""
    counts = bw[sel] * bh[sel]
    t = np.repeat(sel, counts)
    local = np.arange(int(counts.sum())) - np.repeat(np.cumsum(counts) - counts, counts)
    row, col = np.divmod(local, bw[t])
    px, py = x0[t] + col, y0[t] + row
    b1, b2, ok = raster._inside(coef[t].T, px + 0.5, py + 0.5)
    return t[ok], px[ok], py[ok], b1[ok], b2[ok]


def _triangles(seed: int, n: int, size: float) -> tuple[np.ndarray, ...]:
    """Screen-space triangles of up to ``size`` pixels, some with nearly level or upright
    edges, some with corners exactly on pixel centres and some with a corner far off screen
    (the hard cases for spans)."""
    rng = np.random.default_rng(seed)
    centre = rng.uniform(-10, 130, (n, 1, 2))
    corners = centre + rng.uniform(-size, size, (n, 3, 2))
    corners[: n // 4, 1, 1] = corners[: n // 4, 0, 1] + rng.uniform(-1e-7, 1e-7, n // 4)
    corners[n // 4 : n // 2, 2, 0] = corners[n // 4 : n // 2, 0, 0]
    corners[n // 2 : 3 * n // 4] = np.round(corners[n // 2 : 3 * n // 4]) + 0.5
    far = slice(3 * n // 4, 3 * n // 4 + n // 10)  # a corner behind the camera, projected
    corners[far, 0] *= rng.choice([-1e9, 1e9, 1e6], (n // 10, 1))
    x, y = corners[..., 0].ravel(), corners[..., 1].ravel()
    q = rng.uniform(0.5, 1.0, len(x))
    tris = np.arange(3 * n).reshape(n, 3)
    return x, y, q, np.concatenate([tris, tris[:, ::-1]])


@pytest.mark.parametrize("seed", range(6))
def test_row_spans_find_every_fragment_of_a_box_scan_in_its_order(seed: int) -> None:
    x, y, q, tris = _triangles(seed, 400, 40.0)
    keep, coef, _, x0, x1, y0, y1 = raster._setup(x, y, q, tris, 120, 90)
    bw, bh = x1 - x0 + 1, y1 - y0 + 1
    big = np.flatnonzero(np.maximum(bw, bh) > 9)
    assert len(big) > 100
    ours, ref = raster._spans(big, coef, x0, y0, bw, bh), _box_scan(big, coef, x0, y0, bw, bh)
    assert len(ref[0]) > 10_000
    for a, b in zip(ours, ref, strict=True):
        np.testing.assert_array_equal(a, b)


def test_rasterize_matches_the_box_scan_on_a_lid_pass() -> None:
    view = MeshEyes("photoreal", 60, 80)
    a, b, e, f = view._box
    tris = view._lids[1]
    v, _ = view._lid_pose(0.6, 0.0, 0.0)
    x, y, q = view.camera.project(v)
    ours = rasterize(x - e, y - a, q, view.mesh.triangles[tris], f - e, b - a, depth=view._q)
    spans = raster._spans
    try:
        raster._spans = _box_scan
        ref = rasterize(x - e, y - a, q, view.mesh.triangles[tris], f - e, b - a, depth=view._q)
    finally:
        raster._spans = spans
    assert len(ref.pix) > 1000
    for name in ("pix", "tri", "weights", "q"):
        np.testing.assert_array_equal(getattr(ours, name), getattr(ref, name))


def test_interpolation_in_place_equals_the_plain_sum() -> None:
    rng = np.random.default_rng(3)
    tris = rng.integers(0, 500, (800, 3))
    r = Raster(np.arange(5000), rng.integers(0, 800, 5000), rng.random((5000, 3)), np.ones(5000))
    c = tris[r.tri]
    w = r.weights
    for values in (rng.normal(size=(500, 14)), rng.normal(size=500)):
        ww = w if values.ndim == 1 else w[..., None]
        plain = values[c[:, 0]] * ww[:, 0] + values[c[:, 1]] * ww[:, 1] + values[c[:, 2]] * ww[:, 2]
        np.testing.assert_array_equal(r.interpolate(values, tris), plain)


@pytest.mark.slow
@pytest.mark.parametrize("name", ["photoreal", "cartoon", "mannequin"])
def test_lid_states_drawn_over_the_still_layer_equal_a_full_redraw(name: str) -> None:
    view = MeshEyes(name, 120, 160)
    moving, _, eye = view._still
    assert 0 < len(moving) < len(view._lids[1])  # the layer does leave triangles out
    assert len(eye[0]) < len(view._eye[0])  # and hides eyeball pixels (the lower lids')
    for blink in (0.0, 0.05, 0.337, 0.5, 0.81, 1.0):
        layered = view._box_hi(blink, 0.0, 0.0)
        full = view._box_hi(blink, 0.0, 0.0, layered=False)
        np.testing.assert_array_equal(layered, full)
