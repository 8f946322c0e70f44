"""The hm08 head: the vendored files, the lids closing over the eyeball, the smile's anchors,
bit-identical frames, and every thesis design built on it with ``--render mesh``."""

from __future__ import annotations

import csv
import hashlib
import re
from pathlib import Path

import numpy as np
import pytest
from helpers.paths import ROOT
from perceptlab.stimuli.mesh.characters import CHARACTERS_3D
from perceptlab.stimuli.mesh.geometry import head_mesh
from perceptlab.stimuli.mesh.hm08 import ARCHIVE, DATA, load
from perceptlab.stimuli.mesh.parts import EYE
from perceptlab.stimuli.mesh.raster import rasterize
from perceptlab.stimuli.mesh.rig import Rig
from perceptlab.stimuli.mesh.views import MeshEyes, MeshFace, blink_camera
from perceptlab.stimuli.pipeline.build import ClipSpec, build_clips

HM08 = sorted(n for n, c in CHARACTERS_3D.items() if c.shape.targets is not None)
THESIS_NAMES = {"photoreal", "cartoon", "SD", "KB", "CP"}


def test_the_vendored_head_matches_its_provenance_and_licence() -> None:
    provenance = (DATA / "PROVENANCE.md").read_text()
    digest = hashlib.sha256(ARCHIVE.read_bytes()).hexdigest()
    assert f"`hm08_head.npz` sha256 `{digest}`" in provenance
    head = load()
    counts = re.search(r"(\d+) vertices, (\d+) triangles", provenance)
    assert counts is not None
    assert (len(head.vertices), len(head.triangles)) == tuple(map(int, counts.groups()))
    assert len(head.vertices) == 5170 and len(head.triangles) == 10180
    assert np.all(np.diff(head.index) > 0) and head.index.max() < 19158  # hm08 has 19,158
    assert "CC0 1.0 Universal" in (DATA / "LICENSE.md").read_text()
    for name in ("orbicularis03.L", "orbicularis04.R", "head_total", "neck02"):
        assert head.weights[name].shape == (len(head.vertices),)
    assert 0.9 < head.weights["orbicularis03.L"].max() <= 1.0  # 0.9516 in the source


def test_the_thesis_characters_are_hm08_heads_and_the_old_head_is_the_mannequin() -> None:
    assert THESIS_NAMES <= set(HM08)
    assert CHARACTERS_3D["mannequin"].shape.targets is None


def _eye_pixels(name: str, blink: float) -> int:
    """Eyeball pixels in the blink view's camera, with the lids at ``blink``."""
    rig = Rig.of(name)
    cam = blink_camera(name, 240, 320)
    v = rig.pose(blink=blink)
    r = rasterize(*cam.project(v), rig.mesh.triangles, cam.width, cam.height)
    return int((rig.mesh.material[r.tri] == EYE).sum())


@pytest.mark.parametrize("name", HM08)
def test_the_upper_lid_slides_over_the_eyeball_until_none_of_it_shows(name: str) -> None:
    open_, half, closed = (_eye_pixels(name, w) for w in (0.0, 0.5, 1.0))
    assert open_ > 1000, open_  # two open eyes at 320 × 240
    assert 0.15 * open_ < half < 0.8 * open_
    assert closed == 0
    # Sliding, not folding: the closed lid's margin stays outside the eyeball.
    rig = Rig.of(name)
    v = rig.pose(blink=1.0)
    for k, eye in enumerate(rig.mesh.eyes):
        idx = rig.mesh.groups[f"lid{k}u"]
        r = np.linalg.norm(v[idx] - np.asarray(eye.centre), axis=1)
        r0 = np.linalg.norm(rig.mesh.vertices[idx] - np.asarray(eye.centre), axis=1)
        assert np.allclose(r, r0)  # a turn about the centre keeps every distance


@pytest.mark.parametrize("name", HM08)
def test_smile_anchors_move_exactly_by_their_markers(name: str) -> None:
    rig = Rig.of(name)
    rng = np.random.default_rng(3)
    neutral = rng.normal(size=(7, 3))
    markers = neutral + rng.uniform(-6, 6, size=(7, 3))
    v = rig.pose(markers=markers, neutral=neutral)
    moved = v[rig.mesh.anchors] - rig.mesh.vertices[rig.mesh.anchors]
    assert np.abs(moved - (markers - neutral)).max() < 1e-9
    # The forehead does not move with the mouth.
    top = rig.mesh.groups["skin"][rig.mesh.vertices[rig.mesh.groups["skin"], 1] > 60]
    assert np.abs(v[top] - rig.mesh.vertices[top]).max() < 0.05


def test_pitch_turns_the_head_about_the_neck_joints() -> None:
    rig = Rig.of("KB")
    v = rig.pose(upper_deg=10.0)
    eyes = rig.mesh.groups["eyeball0"]
    # The face turns up and back: the eyes rise, the crown goes back; the shoulders stay.
    assert v[eyes, 1].mean() > rig.mesh.vertices[eyes, 1].mean() + 3.0
    shoulders = np.flatnonzero(np.abs(rig.mesh.vertices[:, 0]) > 110)
    assert np.abs(v[shoulders] - rig.mesh.vertices[shoulders]).max() < 0.2  # weights' tails
    both = rig.pose(lower_deg=5.0)  # the lower joint turns the neck too
    neck = rig.mesh.groups["neck"]
    assert np.abs(both[neck] - rig.mesh.vertices[neck]).max() > 1.0


def test_frames_are_the_same_bytes_from_fresh_views() -> None:
    a = MeshEyes("photoreal", 48, 64)
    b = MeshEyes("photoreal", 48, 64)
    for w in (0.0, 0.37, 1.0):
        assert a.draw(w).tobytes() == b.draw(w).tobytes()
    f, g = MeshFace("SD", 48, 64), MeshFace("SD", 48, 64)
    markers = np.zeros((7, 3))
    markers[:2, 1] = 5.0
    one = f.draw(markers, 0.4, 2.0, 1.0, neutral=np.zeros((7, 3)))
    assert one.tobytes() == g.draw(markers, 0.4, 2.0, 1.0, neutral=np.zeros((7, 3))).tobytes()


@pytest.mark.slow
@pytest.mark.parametrize(
    "csv_path", sorted((ROOT / "experiments").glob("*.csv")), ids=lambda p: p.stem
)
def test_every_thesis_design_builds_on_the_hm08_head(tmp_path: Path, csv_path: Path) -> None:
    with csv_path.open(newline="") as fh:
        rows = list(csv.DictReader(fh))
    makes = [k for k in rows[0] if k.startswith("make.")]
    if not makes:
        pytest.skip(f"{csv_path.name} has no make.* columns: its clips are placeholders")
    chosen = {r.get("make.character", ""): r for r in rows}  # one stimulus per character
    specs = []
    for row in chosen.values():
        make = {k[5:]: row[k] for k in makes if row[k] != ""}
        if make.get("model") in ("blink", "smile"):
            specs.append(ClipSpec(row["id"], row["file"], {}, {**make, "render": "mesh"}))
    assert specs
    for spec in specs:
        name = str(spec.make.get("character", "SD" if spec.make["model"] == "smile" else ""))
        if name:
            assert head_mesh(name).shape.targets is not None  # the hm08 head, not the mannequin
    manifest = build_clips(specs, tmp_path, width=64, height=48, progress=False)
    with manifest.open(newline="") as fh:
        assert len(list(csv.DictReader(fh))) == len(specs)
