"""A character's head from the vendored hm08 mesh: the build that assembles its parts into the
renderer's :class:`~perceptlab.stimuli.mesh.geometry.Mesh`.

Notes
-----
Each concern has its file here: the character's rest shape from MakeHuman targets and the
cartoons' stylisation (:mod:`~.shape`); the mouth's interior, corners, line, lips' sides and
teeth (:mod:`~.mouth`); the eyes, the lids' weights, lash line and closing angle
(:mod:`~.lids`); the hair's volume and curtain (:mod:`~.hair`). :func:`build` measures the
face (crown, chin, nose tip), adds the renderer's eyeballs, the upper teeth's band and long
hair, the neck's weights, the groups the rig and cameras use and the seven smile anchors:
the mouth's corners and five points at the parametric head's offsets
(:data:`~perceptlab.stimuli.mesh.geometry.ANCHOR_OFFSETS`, in mouth half-widths).
"""

from __future__ import annotations

from dataclasses import replace
from typing import TYPE_CHECKING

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
from perceptlab.stimuli.mesh.hm08.hair import curtain, scalp
from perceptlab.stimuli.mesh.hm08.lids import closing_angles, eyes_of, lash_line, lid_weights
from perceptlab.stimuli.mesh.hm08.mouth import find_mouth, nearest, teeth
from perceptlab.stimuli.mesh.hm08.shape import shaped

if TYPE_CHECKING:
    from perceptlab.stimuli.mesh.characters import Shape3D
    from perceptlab.stimuli.mesh.geometry import Mesh

ORDER = ("mouth_r", "mouth_l", "lip_upper", "lip_lower", "cheek_r", "cheek_l", "chin")
"""The anchors in the smile markers' order."""


def build(sh: Shape3D) -> Mesh:
    """The :class:`~.geometry.Mesh` of the character whose geometry is ``sh`` (``Shape3D``)."""
    from perceptlab.stimuli.mesh.geometry import ANCHOR_OFFSETS, Mesh

    head = load()
    v0 = shaped(sh.targets, sh.eye_scale, sh.cranium, 6 if sh.cartoon else 0)
    band = teeth(head, v0)
    keep = (head.kind != EYE_R) & (head.kind != EYE_L) & (head.kind != UPPER_TEETH)
    tris, kind = head.triangles[keep], head.kind[keep]
    skin_t = tris[kind == SKIN]
    n0 = len(v0)
    skin = np.unique(skin_t)
    on_skin = np.zeros(n0, bool)
    on_skin[skin] = True
    p = v0[skin]
    mid = np.abs(p[:, 0]) < 1.0
    face = mid & (p[:, 2] > -40.0)
    crown = float(p[:, 1].max())
    chin = float(p[face & (p[:, 1] < -60) & (p[:, 1] > -170), 1].min())
    nose = face & (p[:, 1] < -10) & (p[:, 1] > -70)
    nose_tip = float(p[nose][np.argmax(p[nose, 2]), 1])
    mouth = find_mouth(v0, skin_t, on_skin, nose_tip, chin)
    line_x, line_y = mouth.line
    sh = replace(
        sh,
        crown_y=crown,
        chin_y=chin,
        mouth_y=mouth.y,
        nose_tip_y=nose_tip,
        mouth_half_width=mouth.half_width,
        mouth_line=(tuple(line_x.round(3)), tuple(line_y.round(3))),
    )
    eyes = eyes_of(head, v0, sh)
    sh = replace(sh, eye_x=float(abs(eyes[1].centre[0])), eye_radius=eyes[1].radius)
    lid_w = lid_weights(head, on_skin)
    phi, hair_d, verts = scalp(v0, skin_t, on_skin, mouth.inside, sh)
    material = np.full(len(tris), P.SKIN, np.int8)
    material[(kind == UPPER_TEETH) | (kind == LOWER_TEETH)] = P.TEETH
    material[kind == TONGUE] = P.MOUTH
    uv = np.column_stack([phi, hair_d])
    lash, on_lids = lash_line(verts, v0, tris, kind, material, eyes, lid_w)
    side = mouth.side.copy()
    side[on_lids] = 0.0  # neither lips nor hair are painted on the lids
    # The renderer's eyeballs, the upper teeth's band and long hair after hm08's own vertices.
    groups: dict[str, np.ndarray] = {}
    all_v, all_t, all_m, all_rest, all_uv = [verts], [tris], [material], [v0.copy()], [uv]
    count = len(verts)

    def add(group: str, v, t, code: int, rest, uv_each: list[float]) -> None:
        nonlocal count
        all_v.append(v)
        all_t.append(t + count)
        all_m.append(np.full(len(t), code, np.int8))
        all_rest.append(rest)
        all_uv.append(np.tile(uv_each, (len(v), 1)))
        groups[group] = np.arange(count, count + len(v))
        count += len(v)

    for k, eye in enumerate(eyes):
        ev, et, local = P.eyeball(eye, sh.iris_radius)
        add(f"eyeball{k}", ev, et, P.EYE, local, [float(k), 0.0])
    add("upper_teeth", band[0], band[1], P.TEETH, band[0], [0.0, -500.0])
    if sh.hair == "long":
        hv, ht = curtain(v0[skin], sh.hair_thickness)
        add("hair", hv, ht, P.HAIR, hv, [np.pi, 100.0])
    vertices = np.concatenate(all_v)
    n_all = len(vertices)
    triangles = np.concatenate(all_t)

    def full(a: np.ndarray) -> np.ndarray:
        out = np.zeros(n_all)
        out[: len(a)] = a
        return out

    w = head.weights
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
    front_skin = on_skin & ~mouth.inside & (v0[:, 2] > -30.0)
    anchor = {"mouth_r": mouth.corners[0], "mouth_l": mouth.corners[1]}
    mw = mouth.half_width
    for name, (dx, dy) in ANCHOR_OFFSETS.items():
        mask = front_skin & (
            (side < 0) if name == "lip_lower" else (side > 0) if name == "lip_upper" else True
        )
        anchor[name] = nearest(v0, mask, dx * mw, mouth.y + dy * mw)
    mesh = Mesh(
        vertices=vertices,
        triangles=triangles,
        material=np.concatenate(all_m),
        rest=np.concatenate(all_rest),
        uv=np.concatenate(all_uv),
        groups=groups,
        eyes=(eyes[0], eyes[1]),
        anchors=np.array([anchor[k] for k in ORDER]),
        side=full(side),
        shape=sh,
        weights=weights,
        interior=full(mouth.interior),
        lash=np.concatenate([lash, np.tile([99.0, 0.0], (n_all - n0, 1))]),
        pivots=(head.joints["joint-head"], head.joints["joint-neck"]),
    )
    mesh.close_deg = closing_angles(mesh)
    return mesh
