"""A character's head from the vendored hm08 mesh: macro targets, stylisation, the project's own
eyes, the mouth's interior, hair volume, and the groups and weights the rig needs.

Notes
-----
A character is the base mesh plus a weighted sum of MakeHuman targets (``Shape3D.targets``:
sex and ethnicity at age 25, head and face shape), then, for the cartoons, a smooth scaling of
each eye's surroundings about its centre (``eye_scale``) and of the cranium (``cranium``). The
placeholder eyeballs of hm08 are replaced by the renderer's eyes (iris, pupil, limbus, cornea
bulge) at the helpers' centres, a little inside their radius so the lids rest on them.

Lids: the upper lid's skin is weighted by ``orbicularis03``, the lower lid's by
``orbicularis04`` (the rig's default weights). A blink turns the upper lid's skin about the
x axis through the eye's centre by ``w · θ_close · weight``, so it slides over the eyeball as a
real lid does; ``θ_close`` is found per character by bisection: the smallest angle at which a
frontal view of the eye shows no eyeball pixel, plus :data:`CLOSE_MARGIN_DEG`.

Mouth: hm08's lips meet over a closed mouth bag; its skin behind the lips' front (by more than
:data:`MOUTH_DEPTH_MM`, inside the mouth's box) is the mouth's interior (dark), so a smile that
parts the lips shows a dark cavity and the teeth.
"""

from __future__ import annotations

import numpy as np
from perceptlab.stimuli.mesh import parts as P
from perceptlab.stimuli.mesh.hm08 import (
    EYE_L,
    EYE_R,
    LOWER_TEETH,
    SKIN,
    TONGUE,
    UPPER_TEETH,
    load,
)
from perceptlab.stimuli.mesh.hm08.mouth import lip_sides, teeth_band
from perceptlab.stimuli.mesh.raster import Camera, rasterize, vertex_normals

CLOSE_MARGIN_DEG = 1.5
MOUTH_DEPTH_MM = 3.0
EYE_INSET_MM = 0.5
LID_MIN_WEIGHT = 0.02
TEETH_FORWARD_MM = 4.0


def smoothstep(x, lo: float, hi: float) -> np.ndarray:
    t = np.clip((np.asarray(x, dtype=float) - lo) / (hi - lo), 0.0, 1.0)
    return t * t * (3 - 2 * t)


def rot_x(points: np.ndarray, centre, deg) -> np.ndarray:
    """``points`` turned about the x axis through ``centre`` by ``deg`` (each; positive: the
    front of the eye moves down, as a closing upper lid)."""
    a = np.radians(deg)
    c, s = np.cos(a), np.sin(a)
    p = points - centre
    y = p[:, 1] * c - p[:, 2] * s
    z = p[:, 1] * s + p[:, 2] * c
    return np.column_stack([p[:, 0], y, z]) + centre


def rot_y(points: np.ndarray, centre, deg) -> np.ndarray:
    """``points`` turned about the y axis through ``centre`` (positive: the front moves +x)."""
    a = np.radians(deg)
    c, s = np.cos(a), np.sin(a)
    p = points - centre
    x = p[:, 0] * c + p[:, 2] * s
    z = -p[:, 0] * s + p[:, 2] * c
    return np.column_stack([x, p[:, 1], z]) + centre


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
    if rounds:  # a cartoon's skin is smooth; its lids and lips keep their shape
        keep = np.zeros(len(v))
        for kind in (EYE_R, EYE_L):
            r = np.linalg.norm(v - head.helper_centre(kind, v), axis=1)
            keep = np.maximum(keep, 1.0 - smoothstep(r, 18.0 * eye_scale, 26.0 * eye_scale))
        skin = head.triangles[head.kind == SKIN]
        v = smooth(v, skin, keep, rounds)
    return v


def _margin_psi(v: np.ndarray, idx: np.ndarray, c: np.ndarray, upper: bool):
    """Per lid vertex, its angle ``ψ`` about the eye centre (degrees, up positive, front 0) and
    the margin's ``ψ`` in its column (the lowest of the upper lid, the highest of the lower)."""
    p = v[idx] - c
    psi = np.degrees(np.arctan2(p[:, 1], p[:, 2]))
    bins = np.round(p[:, 0] / 1.5).astype(int)
    margin = np.empty(len(idx))
    for b in np.unique(bins):
        sel = bins == b
        margin[sel] = psi[sel].min() if upper else psi[sel].max()
    return psi, margin


def _eye_pixels(v, tris, material, eye: P.Eye, upper_idx, weights, deg: float) -> int:
    """Eyeball pixels a frontal camera sees of one eye with its upper lid turned ``deg``."""
    c = np.asarray(eye.centre)
    p = v.copy()
    p[upper_idx] = rot_x(v[upper_idx], c, deg * weights)
    cam = Camera.look_at(c + [0, 0, 300.0], c, fov_y_deg=9.0, width=120, height=80)
    x, y, q = cam.project(p)
    r = rasterize(x, y, q, tris, cam.width, cam.height)
    return int((material[r.tri] == P.EYE).sum())


def _hidden_from_front(v: np.ndarray, tris: np.ndarray, top: float, bottom: float) -> np.ndarray:
    """How far (mm) each vertex between heights ``top`` and ``bottom`` lies behind the surface
    a frontal view sees at its position (0 where it is that surface).

    The front surface's depth at a vertex is that of the triangle seen at its pixel, taken at
    the vertex's exact screen position (its plane's inverse depth is affine on screen), so a
    coarse image is enough.
    """
    mid = 0.5 * (top + bottom)
    fov = 2 * np.degrees(np.arctan(0.5 * (top - bottom) / 3000.0))
    height = 320
    width = int(height * 110.0 / (top - bottom))  # ±55 mm across
    cam = Camera.look_at(
        (0.0, mid, 3000.0), (0.0, mid, 0.0), fov_y_deg=fov, width=width, height=height
    )
    x, y, q = cam.project(v)
    p = v[tris]  # only the triangles in the box (the rest of the body is out of view)
    near = (np.abs(p[:, :, 0]) < 60.0).any(axis=1) & (p[:, :, 1] < top + 5).any(axis=1)
    near &= (p[:, :, 1] > bottom - 5).any(axis=1)
    box = tris[near]
    r = rasterize(x, y, q, box, cam.width, cam.height)
    owner = np.full(cam.width * cam.height, -1)
    owner[r.pix] = r.tri
    band = (v[:, 1] < top) & (v[:, 1] > bottom) & (np.abs(v[:, 0]) < 55.0)
    idx = np.flatnonzero(band)
    px = np.clip(np.floor(x[idx]).astype(int), 0, cam.width - 1)
    py = np.clip(np.floor(y[idx]).astype(int), 0, cam.height - 1)
    t = owner[py * cam.width + px]
    ok = t >= 0
    idx, t = idx[ok], box[t[ok]]
    # Barycentric coordinates of each vertex in its seen triangle, on screen.
    x0, y0 = x[t[:, 0]], y[t[:, 0]]
    e1x, e1y = x[t[:, 1]] - x0, y[t[:, 1]] - y0
    e2x, e2y = x[t[:, 2]] - x0, y[t[:, 2]] - y0
    dx, dy = x[idx] - x0, y[idx] - y0
    det = e1x * e2y - e1y * e2x
    b1 = (dx * e2y - dy * e2x) / det
    b2 = (e1x * dy - e1y * dx) / det
    qs = q[t[:, 0]] + b1 * (q[t[:, 1]] - q[t[:, 0]]) + b2 * (q[t[:, 2]] - q[t[:, 0]])
    out = np.zeros(len(v))
    out[idx] = np.clip(1.0 / q[idx] - 1.0 / np.maximum(qs, 1e-12), 0.0, None)
    return out


def _opening(v, tris, material, eye: P.Eye):
    """A function: points' distance (mm, in a frontal view) from the eye's visible eyeball."""
    from scipy.spatial import cKDTree

    c = np.asarray(eye.centre)
    cam = Camera.look_at(c + [0, 0, 3000.0], c, fov_y_deg=1.0, width=240, height=160)
    parts_v = np.concatenate([v, P.eyeball(eye, 5.0)[0]])
    n = len(v)
    ev_t = P.eyeball(eye, 5.0)[1] + n
    all_t = np.concatenate([tris, ev_t])
    mat = np.concatenate([material, np.full(len(ev_t), P.EYE, np.int8)])
    x, y, q = cam.project(parts_v)
    r = rasterize(x, y, q, all_t, cam.width, cam.height)
    pix = r.pix[mat[r.tri] == P.EYE]
    py, px = np.divmod(pix, cam.width)
    tree = cKDTree(np.column_stack([px + 0.5, py + 0.5]))
    mm = cam.mm_per_px(3000.0)

    def distance(points: np.ndarray) -> np.ndarray:
        xs, ys, _ = cam.project(points)
        return tree.query(np.column_stack([xs, ys]))[0] * mm

    return distance


def _curtain(skin: np.ndarray, thickness: float) -> tuple[np.ndarray, np.ndarray]:
    """Long hair: a sheet around the back and sides of the head from the crown's hair down to
    the shoulders, following the head's width and depth where there is a head."""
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


def build(sh):
    """The :class:`~.geometry.Mesh` of the character whose geometry is ``sh`` (``Shape3D``)."""
    from perceptlab.stimuli.mesh.geometry import ANCHOR_OFFSETS, Mesh, hairline

    head = load()
    v0 = shaped(sh.targets, sh.eye_scale, sh.cranium, 6 if sh.cartoon else 0)
    # hm08's teeth sit 15 mm behind the lips' front: brought forward so a smile shows them.
    for tooth, shift in (
        (UPPER_TEETH, (0.0, -1.5, TEETH_FORWARD_MM)),
        (LOWER_TEETH, (0.0, 0.0, TEETH_FORWARD_MM)),
    ):
        v0[np.unique(head.triangles[head.kind == tooth])] += shift
    # hm08's upper teeth are a coarse placeholder (front and back faces sharing vertices, so
    # their normals turn away and they light grey): the project's own band replaces them.
    band = teeth_band(v0[np.unique(head.triangles[head.kind == UPPER_TEETH])])
    keep = (head.kind != EYE_R) & (head.kind != EYE_L) & (head.kind != UPPER_TEETH)
    tris, kind = head.triangles[keep], head.kind[keep]
    n0 = len(v0)
    skin = np.unique(tris[kind == SKIN])
    on_skin = np.zeros(n0, bool)
    on_skin[skin] = True
    p = v0[skin]
    mid = np.abs(p[:, 0]) < 1.0
    face = mid & (p[:, 2] > -40.0)
    crown = float(p[:, 1].max())
    chin = float(p[face & (p[:, 1] < -60) & (p[:, 1] > -170), 1].min())
    nose = face & (p[:, 1] < -10) & (p[:, 1] > -70)
    nose_tip = float(p[nose][np.argmax(p[nose, 2]), 1])
    # The mouth's interior: skin of the lower face hidden from a frontal view (the mouth bag
    # behind the closed lips), found with a depth buffer of the skin seen from the front.
    behind = _hidden_from_front(v0, tris[kind == SKIN], nose_tip - 12.0, chin + 12.0)
    inside = (behind > 0.3) & on_skin & (np.abs(v0[:, 0]) < 40.0) & (v0[:, 2] > -45.0)
    core = np.flatnonzero(inside & (np.abs(v0[:, 0]) < 4.0))
    mouth_y = float(v0[core[np.argmax(v0[core, 2])], 1])
    # The lips' seam: interior vertices sharing a triangle with a visible one (the bag meets
    # the face only there); its outermost vertices on either side are the corners.
    skin_t = tris[kind == SKIN]
    seen_in = inside[skin_t]
    border = skin_t[seen_in.any(axis=1) & ~seen_in.all(axis=1)]
    seam = np.zeros(n0, bool)
    seam[border.ravel()] = True
    seam &= inside & (np.abs(v0[:, 1] - mouth_y) < 8.0)
    seam_idx = np.flatnonzero(seam)
    # Hidden creases beside the mouth (the cheeks' folds) are not the seam: it runs out from
    # the midline without a gap.
    reach = []
    for sgn in (-1.0, 1.0):
        xs = np.sort(np.abs(v0[seam_idx, 0])[np.sign(v0[seam_idx, 0]) * sgn >= 0])
        gaps = np.flatnonzero(np.diff(xs) > 4.0)
        reach.append(xs[gaps[0]] if len(gaps) else xs[-1])
    seam_idx = seam_idx[
        (v0[seam_idx, 0] >= -reach[0] - 1e-9) & (v0[seam_idx, 0] <= reach[1] + 1e-9)
    ]
    corner_r = int(seam_idx[np.argmin(v0[seam_idx, 0])])
    corner_l = int(seam_idx[np.argmax(v0[seam_idx, 0])])
    # The seam zigzags between the two lips' vertices: the mouth line is its fit y = a + b x².
    xs, ys = v0[seam_idx, 0], v0[seam_idx, 1]
    b_, a_ = np.polyfit(xs**2, ys, 1)
    line_x = np.linspace(v0[corner_r, 0], v0[corner_l, 0], 21)
    line_y = a_ + b_ * line_x**2
    mw = 0.5 * (v0[corner_l, 0] - v0[corner_r, 0])
    # The mouth bag darkens with depth behind the lips (its back is in shadow).
    # Even its edge, hidden at rest, is in the lips' shade once they part (lit lip paint
    # there read as a pink lining in a smile).
    interior = np.where(inside, 0.4 + 0.6 * smoothstep(behind, 0.3, 2.0), 0.0)
    # Far behind the lips only the throat's inside is seen, through parted lips (the cartoons'
    # smoothed mouth bag no longer closes it off): dark as the back of a mouth.
    interior[(behind > 0.3) & on_skin & (np.abs(v0[:, 0]) < 40.0) & (v0[:, 2] <= -45.0)] = 1.0
    # Move the corner anchors to the skin surface: the front vertex nearest each corner.
    for_anchor = on_skin & ~inside & (v0[:, 2] > -40.0)

    def nearest(mask, x, y) -> int:
        d = np.where(mask, (v0[:, 0] - x) ** 2 + (v0[:, 1] - y) ** 2, np.inf)
        return int(np.argmin(d))

    corner_r = nearest(for_anchor, v0[corner_r, 0], v0[corner_r, 1])
    corner_l = nearest(for_anchor, v0[corner_l, 0], v0[corner_l, 1])
    # The side of the mouth line: +1 above, −1 below (the lower lip's), on every skin vertex.
    mid_line = np.interp(v0[:, 0], line_x, line_y)
    side = np.where(v0[:, 1] >= mid_line, 1.0, -1.0) * on_skin
    # The line is a fit: the upper lip's tubercle dips below it at the midline. Between the
    # corners the lips' fronts are two separate pieces of mesh; each vertex takes its piece's
    # side, else the tubercle would follow the lower lip and stretch across the parted lips.
    side = lip_sides(v0, skin_t, on_skin & ~inside, side, mouth_y, mw)
    # Inside the mouth the lips' linings face each other: the upper one down, the lower up.
    n_rest = vertex_normals(v0, tris[kind == SKIN])
    lining = inside & (np.abs(n_rest[:, 1]) > 0.3)
    side[lining] = -np.sign(n_rest[lining, 1])
    from dataclasses import replace

    sh = replace(
        sh,
        crown_y=crown,
        chin_y=chin,
        mouth_y=mouth_y,
        nose_tip_y=nose_tip,
        mouth_half_width=float(mw),
        mouth_line=(tuple(line_x.round(3)), tuple(line_y.round(3))),
    )
    # Eyes and the lids' weights.
    eyes = []
    for kind_eye in (EYE_R, EYE_L):
        c = head.helper_centre(kind_eye, v0)
        idx = np.unique(head.triangles[head.kind == kind_eye])
        radius = float(np.linalg.norm(v0[idx] - c, axis=1).mean()) - EYE_INSET_MM
        eyes.append(
            P.Eye(tuple(c), radius, 1.0 if c[0] < 0 else -1.0, sh.fissure_half_width,
                  sh.upper_open_deg, sh.lower_open_deg, (0.0, 0.0, 1.0))
        )  # fmt: skip
    sh = replace(sh, eye_x=float(abs(eyes[1].centre[0])), eye_radius=eyes[1].radius)
    w = head.weights
    lid_w = {
        "lid0u": w["orbicularis03.R"],
        "lid1u": w["orbicularis03.L"],
        "lid0l": w["orbicularis04.R"],
        "lid1l": w["orbicularis04.L"],
    }
    lid_w = {k: np.where(a > LID_MIN_WEIGHT, a, 0.0) * on_skin for k, a in lid_w.items()}
    # Hair: the scalp above a hairline (angle about the head's vertical axis) pushed out.
    zc = -95.0
    phi = np.arctan2(v0[:, 0], v0[:, 2] - zc)
    hair_d = np.where(on_skin, v0[:, 1] - hairline(sh, phi), -500.0)
    hair_d[inside] = -500.0
    verts = v0.copy()
    skin_tris = tris[kind == SKIN]
    if sh.hair != "none":
        n = vertex_normals(v0, skin_tris)
        # Fuller on the crown than over the ears and the nape.
        full_top = 0.45 + 0.55 * smoothstep(v0[:, 1], 10.0, 100.0)
        push = sh.hair_thickness * full_top * smoothstep(hair_d, -2.0, 14.0)
        verts += n * push[:, None]
    material = np.full(len(tris), P.SKIN, np.int8)
    material[(kind == UPPER_TEETH) | (kind == LOWER_TEETH)] = P.TEETH
    material[kind == TONGUE] = P.MOUTH
    uv = np.column_stack([phi, hair_d])
    # The lash line: each lid vertex's distance (mm, frontal view) from its eye's opening.
    lash = np.tile([99.0, 0.0], (n0, 1))
    for k, eye in enumerate(eyes):
        opening = _opening(verts, tris, material, eye)
        for part, upper in (("l", 0.0), ("u", 1.0)):
            idx = np.flatnonzero(lid_w[f"lid{k}{part}"] > 0)
            touched = np.unique(tris[np.isin(tris, idx).any(axis=1) & (kind == SKIN)])
            lash[touched] = np.column_stack([opening(v0[touched]), np.full(len(touched), upper)])
            side[touched] = 0.0  # neither lips nor hair are painted on the lids
    # The renderer's eyeballs.
    groups: dict[str, np.ndarray] = {}
    all_v, all_t, all_m, all_rest, all_uv = [verts], [tris], [material], [v0.copy()], [uv]
    count = len(verts)
    for k, eye in enumerate(eyes):
        ev, et, local = P.eyeball(eye, sh.iris_radius)
        all_v.append(ev)
        all_t.append(et + count)
        all_m.append(np.full(len(et), P.EYE, np.int8))
        all_rest.append(local)
        all_uv.append(np.tile([float(k), 0.0], (len(ev), 1)))
        groups[f"eyeball{k}"] = np.arange(count, count + len(ev))
        count += len(ev)
    all_v.append(band[0])
    all_t.append(band[1] + count)
    all_m.append(np.full(len(band[1]), P.TEETH, np.int8))
    all_rest.append(band[0])
    all_uv.append(np.tile([0.0, -500.0], (len(band[0]), 1)))
    groups["upper_teeth"] = np.arange(count, count + len(band[0]))
    count += len(band[0])
    if sh.hair == "long":
        hv, ht = _curtain(v0[skin], sh.hair_thickness)
        all_v.append(hv)
        all_t.append(ht + count)
        all_m.append(np.full(len(ht), P.HAIR, np.int8))
        all_rest.append(hv)
        all_uv.append(np.tile([np.pi, 100.0], (len(hv), 1)))
        groups["hair"] = np.arange(count, count + len(hv))
        count += len(hv)
    vertices = np.concatenate(all_v)
    n_all = len(vertices)
    triangles = np.concatenate(all_t)

    def full(a: np.ndarray) -> np.ndarray:
        out = np.zeros(n_all)
        out[: len(a)] = a
        return out

    weights = {k: full(a) for k, a in lid_w.items()}
    upper_neck = full(w["head_total"])
    lower_neck = full(
        np.clip(w["head_total"] + w["neck03"] + w["neck02"] + 0.5 * w["neck01"], 0, 1)
    )
    for key in ("eyeball0", "eyeball1", "upper_teeth", "hair"):  # rigid with the head
        if key in groups:
            upper_neck[groups[key]] = 1.0
            lower_neck[groups[key]] = 1.0
    weights["upper_neck"], weights["lower_neck"] = upper_neck, lower_neck
    # The skin the smile moves and the cameras frame: the head down to just below the chin.
    face_skin = np.flatnonzero(on_skin & (v0[:, 1] > chin - 25.0))
    groups["skin"] = face_skin
    groups["head"] = np.flatnonzero(upper_neck > 0.5)
    groups["neck"] = np.flatnonzero((lower_neck > 0.5) & (upper_neck <= 0.5))
    jaw = np.unique(head.triangles[(head.kind == LOWER_TEETH) | (head.kind == TONGUE)])
    groups["jaw"] = jaw
    for key, a in lid_w.items():
        groups[key] = np.flatnonzero(a > 0)
    # Anchors: corners, then the other five at the old offsets (mouth half-widths).
    front_skin = on_skin & ~inside & (v0[:, 2] > -30.0)
    anchor = {"mouth_r": corner_r, "mouth_l": corner_l}
    for name, (dx, dy) in ANCHOR_OFFSETS.items():
        mask = front_skin & (
            (side < 0) if name == "lip_lower" else (side > 0) if name == "lip_upper" else True
        )
        anchor[name] = nearest(mask, dx * mw, mouth_y + dy * mw)
    order = ("mouth_r", "mouth_l", "lip_upper", "lip_lower", "cheek_r", "cheek_l", "chin")
    side_all = full(side)
    mesh = Mesh(
        vertices=vertices,
        triangles=triangles,
        material=np.concatenate(all_m),
        rest=np.concatenate(all_rest),
        uv=np.concatenate(all_uv),
        groups=groups,
        eyes=(eyes[0], eyes[1]),
        anchors=np.array([anchor[k] for k in order]),
        side=side_all,
        shape=sh,
        weights=weights,
        interior=full(interior),
        lash=np.concatenate([lash, np.tile([99.0, 0.0], (n_all - n0, 1))]),
        pivots=(head.joints["joint-head"], head.joints["joint-neck"]),
    )
    # The closing angle: the smallest turn of each upper lid that hides its eyeball.
    close = []
    for k, eye in enumerate(mesh.eyes):
        wk = weights[f"lid{k}u"]
        idx = np.flatnonzero(wk > 0)
        lo, hi = 0.0, 80.0
        for _ in range(14):
            m = 0.5 * (lo + hi)
            seen = _eye_pixels(vertices, triangles, mesh.material, eye, idx, wk[idx], m)
            lo, hi = (m, hi) if seen > 0 else (lo, m)
        close.append(hi + CLOSE_MARGIN_DEG)
    mesh.close_deg = (close[0], close[1])
    return mesh
