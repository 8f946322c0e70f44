"""A vectorised software rasterizer in numpy: perspective camera, z-buffer, barycentrics.

The mesh renderer (:mod:`~.mesh_render`) draws the 3-D characters with it, headless and without
a GPU or any graphics library: a frame is a handful of array operations over all triangles at
once, and the same inputs give bit-identical images on every machine, which keeps the build's
sha256 column stable.

Notes
-----
Camera: a pinhole at ``eye`` looking at ``target``; camera coordinates ``c = R (p − eye)`` with
rows of ``R`` right, up and backward, depth ``d = −c_z``, pixel coordinates
``x = cx + f c_x / d``, ``y = cy − f c_y / d`` (``y`` down, pixel ``(i, j)`` has its centre at
``(i + ½, j + ½)``).

Rasterization: triangles whose screen-space winding shows their back (meshes are wound
counter-clockwise seen from outside) are culled; every pixel centre inside a triangle's bounding
box is tested with the triangle's affine barycentric coordinates ``b1 = a1 x + c1 y + d1``,
``b2 = a2 x + c2 y + d2``, ``b0 = 1 − b1 − b2``. Inverse depth ``q = 1/d`` is affine in screen
space, so it is interpolated linearly and the z-test keeps the largest ``q`` per pixel
(``numpy.maximum.at``). Attributes are interpolated perspective-correctly with weights
``b_k q_k / Σ b_j q_j``.

References
----------
Pineda, J. (1988). A parallel algorithm for polygon rasterization. SIGGRAPH '88, 17–20.

Examples
--------
>>> cam = Camera.look_at((0, 0, 100), (0, 0, 0), fov_y_deg=40, width=64, height=48)
>>> v = np.array([[-99.0, -99, 0], [99, -99, 0], [99, 99, 0], [-99, 99, 0]])
>>> quad = np.array([[0, 1, 2], [0, 2, 3]])  # counter-clockwise seen from the camera
>>> x, y, q = cam.project(v)
>>> len(rasterize(x, y, q, quad, 64, 48).pix), len(rasterize(x, y, q, quad[:, ::-1], 64, 48).pix)
(3072, 0)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Camera:
    """A pinhole camera (positions in mm, image in pixels)."""

    eye: np.ndarray
    rotation: np.ndarray
    focal_px: float
    width: int
    height: int

    @classmethod
    def look_at(
        cls,
        eye: tuple[float, float, float] | np.ndarray,
        target: tuple[float, float, float] | np.ndarray,
        *,
        fov_y_deg: float,
        width: int,
        height: int,
        up: tuple[float, float, float] = (0.0, 1.0, 0.0),
    ) -> Camera:
        """A camera at ``eye`` looking at ``target`` with vertical field of view ``fov_y_deg``."""
        eye_a, target_a = np.asarray(eye, dtype=float), np.asarray(target, dtype=float)
        back = eye_a - target_a
        if not np.linalg.norm(back) > 0:
            raise ValueError("camera: eye and target must differ")
        back /= np.linalg.norm(back)
        right = np.cross(np.asarray(up, dtype=float), back)
        right /= np.linalg.norm(right)
        rotation = np.stack([right, np.cross(back, right), back])
        focal = 0.5 * height / np.tan(np.radians(fov_y_deg) / 2)
        return cls(eye_a, rotation, float(focal), int(width), int(height))

    def scaled(self, factor: int) -> Camera:
        """The same view with ``factor`` × as many pixels each way (for supersampling)."""
        return Camera(
            self.eye, self.rotation, self.focal_px * factor, self.width * factor,
            self.height * factor,
        )  # fmt: skip

    def project(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Pixel coordinates ``x, y`` and inverse depth ``q`` (1/mm) of ``points`` (n × 3)."""
        cam = (np.asarray(points, dtype=float) - self.eye) @ self.rotation.T
        q = 1.0 / np.maximum(-cam[:, 2], 1e-6)
        x = 0.5 * self.width + self.focal_px * cam[:, 0] * q
        y = 0.5 * self.height - self.focal_px * cam[:, 1] * q
        return x, y, q

    def mm_per_px(self, depth_mm: float) -> float:
        """Size of one pixel at ``depth_mm`` from the camera."""
        return depth_mm / self.focal_px


@dataclass
class Raster:
    """The visible surface: one entry per covered pixel.

    Attributes
    ----------
    pix : numpy.ndarray
        Flat pixel indices ``row · width + column`` (sorted, unique).
    tri : numpy.ndarray
        Index of the triangle seen at each pixel.
    weights : numpy.ndarray
        ``(len(pix), 3)`` perspective-correct barycentric weights of its corners.
    q : numpy.ndarray
        Inverse depth at each pixel.
    """

    pix: np.ndarray
    tri: np.ndarray
    weights: np.ndarray
    q: np.ndarray

    def subset(self, mask: np.ndarray, offset: int = 0) -> Raster:
        """The pixels where ``mask`` holds (pixel indices shifted by ``−offset``)."""
        return Raster(self.pix[mask] - offset, self.tri[mask], self.weights[mask], self.q[mask])

    def corners(self, triangles: np.ndarray) -> tuple[tuple[np.ndarray, np.ndarray], ...]:
        """Each pixel's three corners: (vertex indices, weights) per corner (cached)."""
        cache = self.__dict__.setdefault("_corners", {})
        key = id(triangles)
        if key not in cache:
            w = self.weights
            cache[key] = tuple(
                (column[self.tri], np.ascontiguousarray(w[:, k]))
                for k, column in enumerate(_columns(triangles))
            )
        return cache[key]

    def interpolate(
        self, values: np.ndarray, triangles: np.ndarray, rows: np.ndarray | None = None
    ) -> np.ndarray:
        """Per-pixel values of per-vertex ``values`` (n or n × k); with ``rows``, at those
        pixels only (the same numbers as those rows of the whole)."""
        (i0, w0), (i1, w1), (i2, w2) = self.corners(triangles)
        if rows is not None:
            i0, i1, i2, w0, w1, w2 = (a[rows] for a in (i0, i1, i2, w0, w1, w2))
        if values.ndim == 2:
            w0, w1, w2 = w0[:, None], w1[:, None], w2[:, None]
        # (v0 w0 + v1 w1) + v2 w2, the same roundings as the plain expression, in two buffers.
        out = np.take(values, i0, axis=0)
        out *= w0
        part = np.take(values, i1, axis=0)
        part *= w1
        out += part
        np.take(values, i2, axis=0, out=part)
        part *= w2
        out += part
        return out


_COLUMNS: dict[int, tuple[np.ndarray, tuple[np.ndarray, ...]]] = {}


def _columns(triangles: np.ndarray) -> tuple[np.ndarray, ...]:
    """The three corner columns of a triangle array, each contiguous (kept for the arrays a
    view shades every frame with, so a pixel's corners are three flat look-ups)."""
    hit = _COLUMNS.get(id(triangles))
    if hit is None or hit[0] is not triangles:
        if len(_COLUMNS) >= 64:
            _COLUMNS.clear()
        hit = (triangles, tuple(np.ascontiguousarray(triangles[:, k]) for k in range(3)))
        _COLUMNS[id(triangles)] = hit
    return hit[1]


SPAN_SLACK_PX = 0.01
"""How far past a row's computed edge crossings its pixels are still tested."""


def _setup(x: np.ndarray, y: np.ndarray, q: np.ndarray, tris: np.ndarray, w: int, h: int):
    """Front-facing triangles overlapping the image, their plane coefficients and pixel boxes."""
    i0, i1, i2 = (np.ascontiguousarray(tris[:, k]) for k in range(3))
    xa, ya = x[i0], y[i0]
    ex1, ey1 = x[i1] - xa, y[i1] - ya
    ex2, ey2 = x[i2] - xa, y[i2] - ya
    area = ex1 * ey2 - ey1 * ex2  # negative for a front face: y points down on screen
    front = np.flatnonzero(area < -1e-9)
    i0, i1, i2 = i0[front], i1[front], i2[front]
    X = (x[i0], x[i1], x[i2])
    Y = (y[i0], y[i1], y[i2])
    x0 = np.ceil(np.minimum(np.minimum(X[0], X[1]), X[2]) - 0.5).astype(np.int64)
    x1 = np.floor(np.maximum(np.maximum(X[0], X[1]), X[2]) - 0.5).astype(np.int64)
    y0 = np.ceil(np.minimum(np.minimum(Y[0], Y[1]), Y[2]) - 0.5).astype(np.int64)
    y1 = np.floor(np.maximum(np.maximum(Y[0], Y[1]), Y[2]) - 0.5).astype(np.int64)
    np.clip(x0, 0, None, out=x0), np.clip(x1, None, w - 1, out=x1)
    np.clip(y0, 0, None, out=y0), np.clip(y1, None, h - 1, out=y1)
    Q = np.stack([q[i0], q[i1], q[i2]], axis=1)
    sub = np.flatnonzero(
        (x1 >= x0) & (y1 >= y0) & (np.minimum(np.minimum(Q[:, 0], Q[:, 1]), Q[:, 2]) > 0)
    )
    keep = front[sub]
    inv = 1.0 / area[keep]
    ex1, ey1, ex2, ey2 = ex1[keep], ey1[keep], ex2[keep], ey2[keep]
    xa, ya = xa[keep], ya[keep]
    # b1 = cross(p − v0, v2 − v0) / A and b2 = cross(v1 − v0, p − v0) / A, affine in (x, y).
    coef = np.stack(
        [
            ey2 * inv,
            -ex2 * inv,
            (ya * ex2 - xa * ey2) * inv,
            -ey1 * inv,
            ex1 * inv,
            (xa * ey1 - ya * ex1) * inv,
        ],
        axis=1,
    )
    return keep, coef, Q[sub], x0[sub], x1[sub], y0[sub], y1[sub]


def _inside(c: np.ndarray, fx: np.ndarray, fy: np.ndarray):
    b1 = c[0] * fx + c[1] * fy + c[2]
    b2 = c[3] * fx + c[4] * fy + c[5]
    return b1, b2, (b1 >= -1e-9) & (b2 >= -1e-9) & (b1 + b2 <= 1 + 1e-9)


def _block(sel, k: int, coef, x0, y0, bw, bh):
    """Fragments of triangles whose boxes fit in ``k × k`` pixels, tested as ``(len(sel), k²)``
    arrays (row-major in the box). Each product ``c·fx`` (``c·fy``) is taken once per box
    column (row) and the sums in :func:`_inside`'s order, so the numbers are its own."""
    steps = np.arange(k)
    fx = (x0[sel, None] + steps) + 0.5
    fy = (y0[sel, None] + steps) + 0.5
    c = coef[sel]
    sums = []
    for j in (0, 3):  # b = (c_j fx + c_j+1 fy) + c_j+2 at every (row, column) of the box
        b = (c[:, j, None] * fx)[:, None, :] + (c[:, j + 1, None] * fy)[:, :, None]
        b += c[:, j + 2, None, None]
        sums.append(b.reshape(len(sel), k * k))
    b1, b2 = sums
    ok = (b1 >= -1e-9) & (b2 >= -1e-9) & (b1 + b2 <= 1 + 1e-9)
    in_box = (steps < bw[sel, None])[:, None, :] & (steps < bh[sel, None])[:, :, None]
    ok &= in_box.reshape(ok.shape)
    box, cell = np.nonzero(ok)  # the order of a boolean mask's selection
    t = sel[box]
    return t, x0[t] + cell % k, y0[t] + cell // k, b1[ok], b2[ok]


def _spans(sel, coef, x0, y0, bw, bh):
    """Fragments of larger triangles: per box row, the pixels between the row's crossings of
    the three edges, tested exactly as every pixel of the box would be: the same fragments in
    the same order (triangle, row, column) as a scan of the whole box, for fewer tests.

    A crossing is widened by :data:`SPAN_SLACK_PX`; an edge whose slope is too small for its
    crossing to be that accurate (nearly level, or far-off corners) bounds nothing.
    """
    rows = bh[sel]
    tr = np.repeat(sel, rows)
    ry = y0[tr] + (np.arange(int(rows.sum())) - np.repeat(np.cumsum(rows) - rows, rows))
    c = coef[tr].T
    fy = ry + 0.5
    left, right = x0[tr], x0[tr] + bw[tr] - 1
    lo, hi = left - 1.0, right + 1.0
    d1, d2 = c[1] * fy + c[2], c[4] * fy + c[5]
    fx = right + 0.5
    m1 = np.abs(c[0]) * fx + np.abs(c[1]) * fy + np.abs(c[2])
    m2 = np.abs(c[3]) * fx + np.abs(c[4]) * fy + np.abs(c[5])
    # Each barycentric a·fx + d >= 0 bounds fx on one side: rounding moves the crossing by
    # about 1e-15 · m / |a| pixels, so only slopes above 1e-9 · m are trusted.
    for a, d, m in (
        (c[0], d1 + 1e-9, m1),
        (c[3], d2 + 1e-9, m2),
        (-(c[0] + c[3]), 1.0 + 1e-9 - d1 - d2, m1 + m2 + 1.0),
    ):
        steep = np.abs(a) > 1e-9 * (m + 1.0)
        with np.errstate(divide="ignore", invalid="ignore"):
            cross = np.where(steep, -d / np.where(steep, a, 1.0), 0.0)
        np.maximum(lo, np.where(steep & (a > 0), cross, -np.inf), out=lo)
        np.minimum(hi, np.where(steep & (a < 0), cross, np.inf), out=hi)
    lo = np.clip(lo, left - 1.0, right + 1.0)
    hi = np.clip(hi, left - 1.0, right + 1.0)
    first = np.maximum(np.ceil(lo - 0.5 - SPAN_SLACK_PX), left).astype(np.int64)
    last = np.minimum(np.floor(hi - 0.5 + SPAN_SLACK_PX), right).astype(np.int64)
    counts = np.maximum(last - first + 1, 0)
    t = np.repeat(tr, counts)
    px = np.repeat(first, counts) + (
        np.arange(int(counts.sum())) - np.repeat(np.cumsum(counts) - counts, counts)
    )
    py = np.repeat(ry, counts)
    # _inside's sums, (c0 fx + c1 fy) + c2, with the row's products and constants repeated
    # along it rather than gathered per pixel: the same numbers.
    fx = px + 0.5
    sums = []
    for j in (0, 3):
        b = np.repeat(c[j], counts) * fx
        b += np.repeat(c[j + 1] * fy, counts)
        b += np.repeat(c[j + 2], counts)
        sums.append(b)
    b1, b2 = sums
    ok = (b1 >= -1e-9) & (b2 >= -1e-9) & (b1 + b2 <= 1 + 1e-9)
    return t[ok], px[ok], py[ok], b1[ok], b2[ok]


def rasterize(
    x: np.ndarray,
    y: np.ndarray,
    q: np.ndarray,
    triangles: np.ndarray,
    width: int,
    height: int,
    *,
    depth: np.ndarray | None = None,
) -> Raster:
    """The front-most front-facing triangle at each pixel centre.

    Parameters
    ----------
    x, y, q : numpy.ndarray
        Screen coordinates and inverse depth per vertex (:meth:`Camera.project`).
    triangles : numpy.ndarray
        ``(t, 3)`` vertex indices, counter-clockwise seen from outside.
    width, height : int
        Image size in pixels.
    depth : numpy.ndarray, optional
        Flat inverse-depth buffer of what is already drawn (``width · height``); only fragments
        nearer than it are kept, so a pass can draw over a cached one. Not modified.

    Returns
    -------
    Raster
        Covered pixels, their triangle and weights.
    """
    tris = np.asarray(triangles, dtype=np.int64)
    keep, coef, Q, x0, x1, y0, y1 = _setup(x, y, q, tris, width, height)
    empty = Raster(np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros((0, 3)), np.zeros(0))
    bw, bh = x1 - x0 + 1, y1 - y0 + 1
    parts = []
    small = np.maximum(bw, bh)
    for lo, hi in ((0, 3), (3, 6), (6, 9)):  # most triangles: a fixed block, broadcast
        sel = np.flatnonzero((small > lo) & (small <= hi))
        if len(sel):
            parts.append(_block(sel, hi, coef, x0, y0, bw, bh))
    big = np.flatnonzero(small > 9)
    if len(big):
        parts.append(_spans(big, coef, x0, y0, bw, bh))
    if not parts:
        return empty
    t, px, py, b1, b2 = (np.concatenate(p) for p in zip(*parts, strict=True))
    pix = py * width + px
    # q0 + b1 (q1 − q0) + b2 (q2 − q0), the differences taken once per triangle.
    q0, dq1, dq2 = Q[:, 0], Q[:, 1] - Q[:, 0], Q[:, 2] - Q[:, 0]
    frag_q = q0[t] + b1 * dq1[t] + b2 * dq2[t]
    zbuf = np.full(width * height, -np.inf) if depth is None else np.array(depth, dtype=float)
    np.maximum.at(zbuf, pix, frag_q)
    won = frag_q >= zbuf[pix]
    if depth is not None:
        won &= frag_q > depth[pix]
    owner = np.full(width * height, -1, dtype=np.int64)
    owner[pix[won]] = np.flatnonzero(won)  # one winner per pixel (ties: any of them)
    mask = owner >= 0
    best = owner[mask]
    if len(best) == 0:
        return empty
    tb, g1, g2 = t[best], b1[best], b2[best]
    b = Q[tb]
    b[:, 0] *= 1.0 - g1 - g2
    b[:, 1] *= g1
    b[:, 2] *= g2
    b /= ((b[:, 0] + b[:, 1]) + b[:, 2])[:, None]  # b.sum(axis=1)'s sums, without its reduce
    return Raster(np.flatnonzero(mask), keep[tb], b, frag_q[best])


def vertex_normals(vertices: np.ndarray, triangles: np.ndarray, unit: bool = True) -> np.ndarray:
    """Unit normals per vertex: the area-weighted sum of the adjacent faces' normals
    (``unit=False``: the sums, for vertices whose every face is in ``triangles``)."""
    v = vertices[triangles]
    face = np.cross(v[:, 1] - v[:, 0], v[:, 2] - v[:, 0])
    n = np.zeros_like(vertices)
    for k in range(3):
        for axis in range(3):
            n[:, axis] += np.bincount(triangles[:, k], face[:, axis], minlength=len(vertices))
    if not unit:
        return n
    length = np.linalg.norm(n, axis=1, keepdims=True)
    return n / np.maximum(length, 1e-12)


def downsample(image: np.ndarray, factor: int) -> np.ndarray:
    """Box-filter an ``(h·factor, w·factor, c)`` image to ``(h, w, c)`` (supersampling)."""
    if factor == 1:
        return image
    out = np.zeros((image.shape[0] // factor, image.shape[1] // factor, image.shape[2]))
    for i in range(factor):
        for j in range(factor):
            out += image[i::factor, j::factor]
    return out / (factor * factor)
