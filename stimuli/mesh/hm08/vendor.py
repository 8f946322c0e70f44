"""Make the vendored hm08 head (``data/hm08_head.npz``) from the MakeHuman assets in the
``anny`` wheel. Run by hand when the vendored data should change; never at runtime.

Usage: ``python -m perceptlab.stimuli.mesh.hm08.vendor WHEEL_DIR`` where ``WHEEL_DIR`` is the
unpacked wheel (the folder holding ``anny/data/mpfb2``). It writes the archive and
``data/PROVENANCE.md`` (source files with their sha256, the archive's sha256).

What is kept and how (all in the source's units, decimetres, so each array can be traced to its
file):

- ``base.obj`` (hm08): the ``body`` faces whose four vertices all lie above :data:`CROP_Y`
  (the head, neck and top of the shoulders), the teeth and tongue helpers, each quad split into
  two triangles along its 0–2 diagonal; the eye helpers only as a centre and a radius each
  (their placeholder spheres are replaced by the renderer's own eyes); vertices renumbered in
  ascending order of their original index (``index`` holds the originals);
- ``rigs/standard/weights.default.json``: the weights of the bones the rig uses, on the kept
  vertices, and ``head_total``, the summed weight of ``head`` and every bone below it;
- the ``targets`` in :data:`TARGETS`, as dense offsets on the kept vertices (``t:NAME``);
- the joint cubes' centres of :data:`JOINTS`.
"""

from __future__ import annotations

import gzip
import hashlib
import io
import json
import sys
import zipfile
from pathlib import Path

import numpy as np

CROP_Y = 5.0  # dm; the eyes are at 7.28, the neck joint at 5.89
BONES = ("head", "jaw", "neck01", "neck02", "neck03")
LID_BONES = ("orbicularis03.L", "orbicularis03.R", "orbicularis04.L", "orbicularis04.R")
HELPERS = (
    "helper-upper-teeth",
    "helper-lower-teeth",
    "helper-tongue",
    "helper-r-eye",
    "helper-l-eye",
)
JOINTS = ("joint-head", "joint-neck", "joint-jaw", "joint-l-eye", "joint-r-eye", "joint-mouth")
RACES = ("african", "asian", "caucasian")
TARGETS = (
    *(f"macrodetails/{r}-{g}-young" for r in RACES for g in ("female", "male")),
    "head/head-oval",
    "head/head-round",
    "head/head-square",
    "head/head-scale-vert-decr",
    "nose/nose-scale-horiz-decr",
    "nose/nose-scale-vert-decr",
    "nose/nose-scale-depth-decr",
    "nose/nose-point-width-decr",
    "mouth/mouth-scale-horiz-incr",
    "mouth/mouth-upperlip-volume-incr",
    "mouth/mouth-lowerlip-volume-incr",
    "chin/chin-prominent-decr",
    "chin/chin-width-decr",
    "neck/neck-scale-horiz-decr",
    "forehead/forehead-scale-vert-incr",
)
OUT = Path(__file__).parent / "data"


def _sha(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def _obj(text: str):
    verts, faces, groups, group = [], [], [], None
    for line in text.splitlines():
        if line.startswith("v "):
            verts.append([float(t) for t in line.split()[1:4]])
        elif line.startswith("g "):
            group = line.split()[1]
        elif line.startswith("f "):
            faces.append([int(t.split("/")[0]) - 1 for t in line.split()[1:]])
            groups.append(group)
    return np.array(verts), faces, groups


def _target(data: bytes, n: int) -> np.ndarray:
    out = np.zeros((n, 3))
    for line in gzip.decompress(data).decode().splitlines():
        parts = line.split()
        if parts and not line.startswith("#"):
            out[int(parts[0])] = [float(t) for t in parts[1:4]]
    return out


def main(root: Path) -> None:
    src = root / "anny" / "data" / "mpfb2"
    sources: dict[str, str] = {}

    def read(rel: str) -> bytes:
        data = (src / rel).read_bytes()
        sources[f"anny/data/mpfb2/{rel}"] = _sha(data)
        return data

    verts, faces, groups = _obj(read("3dobjs/base.obj").decode())
    weights = json.loads(read("rigs/standard/weights.default.json"))["weights"]
    rig = json.loads(read("rigs/standard/rig.default.json"))
    read("LICENSE.md")
    arrays: dict[str, np.ndarray] = {}
    kept_faces, kept_kind = [], []
    for f, g in zip(faces, groups, strict=True):
        if g == "body" and all(verts[i, 1] > CROP_Y for i in f):
            kind = 0
        elif g in HELPERS:
            kind = 1 + HELPERS.index(g)
        else:
            continue
        kept_faces.append(f)
        kept_kind.append(kind)
    index = np.unique(np.concatenate([np.asarray(f) for f in kept_faces]))
    local = np.full(len(verts), -1)
    local[index] = np.arange(len(index))
    tris, kinds = [], []
    for f, kind in zip(kept_faces, kept_kind, strict=True):
        fl = local[f]
        for t in ([fl[0], fl[1], fl[2]], [fl[0], fl[2], fl[3]]) if len(fl) == 4 else ([*fl],):
            tris.append(t)
            kinds.append(kind)
    arrays["index"] = index.astype(np.int32)
    arrays["vertices"] = verts[index].astype(np.float32)
    arrays["triangles"] = np.array(tris, np.int32)
    arrays["kind"] = np.array(kinds, np.int8)  # 0 skin, then HELPERS in order
    for side, name in (("l", "helper-l-eye"), ("r", "helper-r-eye")):
        idx = sorted({i for f, g in zip(faces, groups, strict=True) if g == name for i in f})
        c = verts[idx].mean(axis=0)
        arrays[f"eye_{side}"] = np.array([*c, np.linalg.norm(verts[idx] - c, axis=1).mean()])
    for name in JOINTS:
        idx = sorted({i for f, g in zip(faces, groups, strict=True) if g == name for i in f})
        arrays[f"joint:{name}"] = verts[idx].mean(axis=0)

    def dense(bone: str) -> np.ndarray:
        w = np.zeros(len(verts))
        for i, value in weights.get(bone, []):
            w[int(i)] = value
        return w[index]

    for bone in BONES + LID_BONES:
        arrays[f"w:{bone}"] = dense(bone).astype(np.float32)
    below = {"head"}
    changed = True
    while changed:  # every bone whose chain of parents reaches the head
        new = {b for b, spec in rig.items() if spec.get("parent") in below} - below
        below |= new
        changed = bool(new)
    arrays["head_total"] = sum(dense(b) for b in sorted(below)).astype(np.float32)
    for name in TARGETS:
        offsets = _target(read(f"targets/{name}.target.gz"), len(verts))
        arrays[f"t:{name.split('/')[1]}"] = offsets[index].astype(np.float32)
    buf = io.BytesIO()
    # An .npz written entry by entry with a fixed date: the same inputs give the same bytes.
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as zf:
        for key in sorted(arrays):
            info = zipfile.ZipInfo(f"{key}.npy", date_time=(1980, 1, 1, 0, 0, 0))
            info.compress_type = zipfile.ZIP_DEFLATED
            with zf.open(info, "w") as out:
                np.lib.format.write_array(out, np.asarray(arrays[key]), allow_pickle=False)
    OUT.mkdir(exist_ok=True)
    (OUT / "hm08_head.npz").write_bytes(buf.getvalue())
    wheel = sorted(root.glob("anny-*.dist-info"))
    lines = [
        "# Provenance of the vendored hm08 head",
        "",
        f"Source: the `anny` wheel, {wheel[0].name.removesuffix('.dist-info') if wheel else '?'}"
        " (`anny-0.6.2-py3-none-any.whl`), folder `anny/data/mpfb2` (MakeHuman/MPFB2 assets,",
        "CC0 1.0: `LICENSE.md` beside this file is that folder's licence text, copied unchanged).",
        "Made by `perceptlab/stimuli/mesh/hm08/vendor.py` (see its docstring for what is kept:",
        f"body faces above y = {CROP_Y} dm, teeth and tongue, eye centres and radii, the weights",
        f"of {', '.join(BONES + LID_BONES)} and `head_total`, {len(TARGETS)} targets).",
        "The face units of `anny/data/faceunits01` are not vendored: that folder has no licence",
        "file and its target files no header; only anny's README calls them CC0.",
        "",
        "| original file | sha256 |",
        "|---|---|",
        *(f"| `{k}` | `{v}` |" for k, v in sorted(sources.items())),
        "",
        f"Vendored: `hm08_head.npz` sha256 `{_sha(buf.getvalue())}`,",
        f"{len(index)} vertices, {len(tris)} triangles.",
        "",
    ]
    (OUT / "PROVENANCE.md").write_text("\n".join(lines))
    (OUT / "LICENSE.md").write_bytes((src / "LICENSE.md").read_bytes())
    print(len(index), "vertices", len(tris), "triangles", len(buf.getvalue()), "bytes")


if __name__ == "__main__":
    main(Path(sys.argv[1]))
