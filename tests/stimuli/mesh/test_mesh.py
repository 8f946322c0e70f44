"""The mesh renderer: rasterizer, head mesh, rig and rendered clips measured on their pixels."""

from __future__ import annotations

import csv
import subprocess
import sys
import textwrap
from pathlib import Path

import imageio_ffmpeg
import numpy as np
import pytest
from helpers.paths import ROOT
from helpers.tracking import follow_patch
from perceptlab.stimuli.mesh.characters import CHARACTERS_3D, character3d
from perceptlab.stimuli.mesh.geometry import head_mesh
from perceptlab.stimuli.mesh.parts import lid_margins
from perceptlab.stimuli.mesh.raster import Camera, rasterize, vertex_normals
from perceptlab.stimuli.mesh.rig import UPPER_NECK, Rig
from perceptlab.stimuli.mesh.views import (
    INTEROCULAR_FRACTION,
    SUPERSAMPLE,
    MeshEyes,
    mesh_eyes,
    mesh_face,
    use_renderer,
)
from perceptlab.stimuli.models.recordings import smile_data
from perceptlab.stimuli.models.smiles import CONDITIONS, condition
from perceptlab.stimuli.pipeline.build import ClipSpec, build_clips
from perceptlab.stimuli.pipeline.clip import read_curve_csv
from perceptlab.stimuli.schematic.face import EyeRegion, character


def _decode(path: Path) -> np.ndarray:
    gen = imageio_ffmpeg.read_frames(str(path))
    meta = next(gen)
    w, h = meta["size"]
    return np.stack([np.frombuffer(f, dtype=np.uint8).reshape(h, w, 3) for f in gen])


# --- rasterizer -------------------------------------------------------------------------------


def test_rasterizer_covers_a_quad_culls_its_back_and_keeps_the_nearest_surface() -> None:
    cam = Camera.look_at((0, 0, 100), (0, 0, 0), fov_y_deg=40, width=64, height=48)
    quad = np.array([[0, 1, 2], [0, 2, 3]])
    near = np.array([[-99.0, -99, 0], [99, -99, 0], [99, 99, 0], [-99, 99, 0]])
    far = near - [0, 0, 10]
    both = np.concatenate([far, near])
    r = rasterize(*cam.project(both), np.concatenate([quad, quad + 4]), 64, 48)
    assert len(r.pix) == 64 * 48 and (r.tri >= 2).all()  # the near quad everywhere
    assert len(rasterize(*cam.project(near), quad[:, ::-1], 64, 48).pix) == 0  # back face
    # A depth buffer from an earlier pass keeps what is nearer than the new triangles.
    first = rasterize(*cam.project(near), quad, 64, 48)
    depth = np.full(64 * 48, -np.inf)
    depth[first.pix] = first.q
    assert len(rasterize(*cam.project(far), quad, 64, 48, depth=depth).pix) == 0


def test_rasterized_sphere_matches_its_projected_disc_and_interpolates_perspective_correctly():
    theta, phi = np.linspace(np.pi / 2, -np.pi / 2, 90), np.linspace(-np.pi, np.pi, 160)
    T, P = np.meshgrid(theta, phi[:-1], indexing="ij")
    v = 40 * np.stack([np.cos(T) * np.sin(P), np.sin(T), np.cos(T) * np.cos(P)], -1)
    v = v.reshape(-1, 3)
    rows, cols = T.shape
    i, j = np.meshgrid(np.arange(rows - 1), np.arange(cols), indexing="ij")
    a, b = (i * cols + j).ravel(), ((i + 1) * cols + j).ravel()
    c, d = (i * cols + (j + 1) % cols).ravel(), ((i + 1) * cols + (j + 1) % cols).ravel()
    tris = np.concatenate([np.stack([a, b, c], 1), np.stack([b, d, c], 1)])
    cam = Camera.look_at((0, 0, 300), (0, 0, 0), fov_y_deg=25, width=320, height=240)
    r = rasterize(*cam.project(v), tris, 320, 240)
    radius_px = 40 * cam.focal_px / np.sqrt(300**2 - 40**2)  # the silhouette's cone
    assert abs(len(r.pix) - np.pi * radius_px**2) < 0.01 * np.pi * radius_px**2
    # World z interpolated at each pixel lies on the sphere along that pixel's ray.
    z = r.interpolate(v[:, 2], tris)
    px, py = (r.pix % 320) + 0.5, (r.pix // 320) + 0.5
    dirs = np.stack([(px - 160) / cam.focal_px, (120 - py) / cam.focal_px, -np.ones_like(px)], 1)
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    oc = np.array([0.0, 0.0, 300.0])
    bq = dirs @ oc
    hit = -bq - np.sqrt(np.clip(bq**2 - (oc @ oc - 40**2), 0, None))
    exact = 300 + hit * dirs[:, 2]
    inner = np.hypot(px - 160, py - 120) < 0.9 * radius_px  # away from the faceted rim
    assert np.abs(z - exact)[inner].max() < 0.2  # mm, the facets' sag at this tessellation


# --- mesh and rig -----------------------------------------------------------------------------


@pytest.mark.parametrize("name", ["mannequin"])
def test_every_character_builds_a_closed_outward_mesh_with_its_anchors(name: str) -> None:
    """The parametric head's own geometry (the hm08 heads: tests/stimuli/mesh/test_hm08.py)."""
    mesh = head_mesh(name)
    sh = mesh.shape
    assert mesh.triangles.min() >= 0 and mesh.triangles.max() < len(mesh.vertices)
    skin = mesh.groups["skin"]
    n = vertex_normals(mesh.vertices, mesh.triangles)[skin]
    centre = np.array([0.0, 0.0, -80.0])
    outward = ((mesh.vertices[skin] - centre) * n).sum(axis=1) > 0
    assert outward.mean() > 0.97
    mouth_r, mouth_l = mesh.vertices[mesh.anchors[:2]]
    assert np.allclose([mouth_r[0], mouth_l[0]], [-sh.mouth_half_width, sh.mouth_half_width])
    assert mouth_r[1] == mouth_l[1] == sh.mouth_y
    upper, lower = mesh.anchors[2:4]
    assert mesh.side[upper] == 1 and mesh.side[lower] == -1  # each lip on its own side
    # At rest the split mouth is closed: both copies of the mouth line coincide.
    on_line = skin[np.isclose(mesh.vertices[skin, 1], sh.mouth_y)]
    up, down = on_line[mesh.side[on_line] > 0], on_line[mesh.side[on_line] < 0]
    assert len(down) > 10
    pairs = {tuple(np.round(mesh.vertices[k], 9)) for k in up}
    assert all(tuple(np.round(mesh.vertices[k], 9)) in pairs for k in down)


def _smile(name: str = "SD_p2") -> np.ndarray:
    return next(s for s in smile_data() if s.smile == name).vertices


@pytest.mark.parametrize("name", ["photoreal", "CP"])
def test_rig_moves_each_anchor_exactly_by_its_markers_displacement_in_every_condition(name):
    rig = Rig.of(name)
    V = _smile()
    for cond in CONDITIONS:
        shown = condition(V, cond)
        for t in (len(V) // 4, len(V) // 2):
            posed = rig.pose(markers=shown[t], neutral=V[0])
            moved = posed[rig.mesh.anchors] - rig.mesh.vertices[rig.mesh.anchors]
            assert np.abs(moved - (shown[t] - V[0])).max() < 1e-9, (cond, t)


def test_rig_parts_the_lips_keeps_the_forehead_still_and_pitches_about_the_neck() -> None:
    # The parametric head's split mouth and rigid pitch (the hm08 heads: test_hm08.py).
    rig = Rig.of("mannequin")
    mesh = rig.mesh
    d = np.zeros((7, 3))
    d[2, 1], d[3, 1] = 2.0, -4.0  # lip_upper up 2 mm, lip_lower down 4 mm: the mouth opens
    v = rig.pose(markers=d, neutral=np.zeros((7, 3)))
    skin = mesh.groups["skin"]
    mid = skin[
        (np.abs(mesh.vertices[skin, 0]) < 1e-9) & (mesh.vertices[skin, 1] == mesh.shape.mouth_y)
    ]
    up, down = mid[mesh.side[mid] > 0], mid[mesh.side[mid] < 0]
    gap = v[up, 1].mean() - v[down, 1].mean()
    assert 4.0 < gap <= 6.0 + 1e-9  # each side of the mouth line follows its own lip
    still = skin[mesh.vertices[skin, 1] > 30]
    assert np.abs(v[still] - mesh.vertices[still]).max() < 1e-3
    # Pitch is a rigid turn of the head about the upper-neck joint; backward raises the nose.
    head = mesh.groups["head"]
    p = rig.pose(upper_deg=10.0)
    dist = lambda a: np.linalg.norm(a - UPPER_NECK, axis=1)  # noqa: E731
    assert np.allclose(dist(p[head]), dist(mesh.vertices[head]))
    tip = head[np.argmax(mesh.vertices[head, 2])]
    assert p[tip, 1] > mesh.vertices[tip, 1] + 5
    vp, n = rig.pose_normals(upper_deg=10.0, lower_deg=-5.0, markers=d, neutral=np.zeros((7, 3)))
    assert np.allclose(vp, rig.pose(upper_deg=10.0, lower_deg=-5.0, markers=d))
    assert np.abs(n - vertex_normals(vp, mesh.triangles))[skin].max() < 0.05


def test_closed_lids_meet_and_open_lids_leave_the_iris_visible() -> None:
    eye = head_mesh("mannequin").eyes[0]  # the parametric lids' margins
    phi = np.radians(np.linspace(-60, 60, 25))
    up, low, _ = lid_margins(eye, phi, 1.0)
    assert np.all(up <= low + 1e-12) and np.all(low - up < np.radians(1.0))
    up, low, _ = lid_margins(eye, phi, 0.0)
    assert np.all(up - low > 0) and np.degrees(up - low).max() > 40


# --- rendered frames --------------------------------------------------------------------------


def _eye_boxes(view: MeshEyes) -> list[tuple[slice, slice]]:
    """Pixel boxes around each eye's fissure (from the camera and the eye's geometry)."""
    boxes = []
    for eye in view.mesh.eyes:
        c = np.asarray(eye.centre)
        half, r = eye.fissure_half_width + 1.5, eye.radius + 2
        corners = c + np.array([[-half, -r, r], [half, r, r]])
        x, y, _ = view.camera.project(corners)
        x, y = np.sort(x / SUPERSAMPLE), np.sort(y / SUPERSAMPLE)
        boxes.append((slice(int(y[0]), int(y[1]) + 1), slice(int(x[0]), int(x[1]) + 1)))
    return boxes


def _eye_area(frames: np.ndarray, name: str, boxes: list[tuple[slice, slice]]) -> np.ndarray:
    """Pixels per frame that are sclera-white (all channels within 12 % of each other) or whose
    chromaticity is nearer the iris's than the skin's or the lid's."""
    look = character3d(name).look
    lid = np.asarray(look.skin) * [0.97, 0.9, 0.88]
    refs = np.array([look.iris, look.skin, lid, look.blush], float)
    refs = refs / refs.sum(axis=1, keepdims=True)
    total = np.zeros(len(frames), int)
    for rows, cols in boxes:
        f = frames[:, rows, cols].astype(float)
        top, low = f.max(axis=-1), f.min(axis=-1)
        sclera = (low > 0.88 * top) & (top > 110)
        chroma = f / np.maximum(f.sum(axis=-1), 1)[..., None]
        nearest = np.argmin(((chroma[..., None, :] - refs) ** 2).sum(-1), axis=-1)
        iris = (nearest == 0) & (top > 45)
        total += (sclera | iris).sum(axis=(1, 2))
    return total


@pytest.mark.parametrize("name", ["photoreal", "cartoon"])
def test_visible_eye_shrinks_with_the_closure_and_vanishes_when_closed(name: str) -> None:
    view = mesh_eyes(name, 240, 320)
    w = np.linspace(0.0, 1.0, 11)
    frames = np.stack([view.draw(x, 0.0, 0.0) for x in w])
    area = _eye_area(frames, name, _eye_boxes(view))
    assert area[0] > 600 and area[-1] < 0.03 * area[0]  # closed: only highlights remain
    assert np.all(np.diff(area) <= 0)
    assert np.corrcoef(area, 1 - w)[0, 1] > 0.98


@pytest.mark.parametrize("name", ["photoreal", "cartoon"])
def test_blink_view_puts_the_pupils_at_the_schematic_views_distance(name: str) -> None:
    view = mesh_eyes(name, 240, 320)
    frame = view.draw(0.0).astype(int)
    centres = []
    for eye in view.mesh.eyes:  # a box on the iris: the lash lines and outlines are dark too
        c = np.asarray(eye.centre) + [0.0, 0.0, eye.radius]
        r = view.mesh.shape.iris_radius
        x, y, _ = view.camera.project(c + np.array([[-r, -r, 0.0], [r, r, 0.0]]))
        x, y = np.sort(x / SUPERSAMPLE), np.sort(y / SUPERSAMPLE)
        rows, cols = slice(int(y[0]), int(y[1]) + 1), slice(int(x[0]), int(x[1]) + 1)
        dark = frame[rows, cols].max(axis=-1) < 40  # the pupil
        ys, xs = np.nonzero(dark)
        keep = np.abs(ys - np.median(ys)) < 4
        centres.append(cols.start + xs[keep].mean() + 0.5)
    assert abs((centres[1] - centres[0]) / 320 - INTEROCULAR_FRACTION) < 0.01


@pytest.mark.parametrize("name", sorted(CHARACTERS_3D))
def test_smile_view_keeps_the_whole_head_in_frame_at_the_thesis_pitch(name: str) -> None:
    view = mesh_face(name, 240, 320)
    rig, cam = view.rig, view.camera
    head = rig.mesh.groups["skin"]  # scalp and hair volume, face, jaw
    for lower, upper in ((16.0, 4.0), (-6.0, -2.0), (0.0, 0.0)):  # 12° + 3° and the noise
        x, y, _ = cam.project(rig.pose(lower_deg=lower, upper_deg=upper)[head])
        assert x.min() > 0 and x.max() < cam.width, (lower, upper)
        assert y.min() > 0 and y.max() < cam.height, (lower, upper)


@pytest.mark.slow
@pytest.mark.parametrize("character,blur", [("photoreal", "blur"), ("cartoon", "none")])
def test_blink_clip_eye_area_follows_the_blink_curve(tmp_path: Path, character, blur) -> None:
    make = {"model": "blink", "profile": "model", "duration_frames": 11, "blur": blur}
    spec = ClipSpec("b", "b.mp4", {}, {**make, "character": character, "render": "mesh"})
    build_clips([spec], tmp_path, progress=False)
    frames = _decode(tmp_path / "b.mp4")
    curve = read_curve_csv(tmp_path / "b.csv")
    closure = curve["blink_shutter" if blur == "blur" else "blink"]
    area = _eye_area(frames, character, _eye_boxes(mesh_eyes(character, 240, 320)))
    r = np.corrcoef(area, 1 - closure)[0, 1]
    assert r > 0.95, r
    assert closure.max() == pytest.approx(1.0, abs=0.15) and area.min() < 0.15 * area.max()


@pytest.mark.slow
def test_smile_clip_mouth_corner_follows_the_markers_curve(tmp_path: Path) -> None:
    """The left mouth corner of KB's posed smile, in its SN-TN and SL-TL clips (H.264, 320 x
    240), moves on screen as the rig's mouth_l anchor projects: its 11 x 11 patch of the
    neutral first frame followed through the decoded frames (grey) by least SSD, sub-pixel
    (``helpers.tracking``), each frame searched around the last one's shift."""
    rec = next(s for s in smile_data() if s.smile == "KB_p1")  # mouth corner moves 14.5 mm
    make = {
        "model": "smile",
        "smile_type": "posed",
        "sample": 1,
        "actor": "KB",
        "character": "KB",
        "head_motion": "without",
        "blinks": "none",
        "lead_ms": 0,
        "tail_ms": 0,
        "render": "mesh",
    }
    specs = [
        ClipSpec(c, f"{c}.mp4", {}, {**make, "space": s, "time": t})
        for c, s, t in (("SN-TN", "nonlinear", "nonlinear"), ("SL-TL", "linear", "linear"))
    ]
    fps = 15  # enough frames to follow the corner, half the rendering of 30 fps
    build_clips(specs, tmp_path, fps=fps, progress=False)
    view = mesh_face("KB", 240, 320)
    rig = view.rig
    tracks = {}
    for spec in specs:
        frames = _decode(tmp_path / spec.file)
        shown = condition(rec.vertices, spec.stimulus)
        t_src = np.arange(len(shown)) / rec.fps
        t_out = np.arange(len(frames)) / fps
        flat = shown.reshape(len(shown), -1)
        at_fps = np.stack([np.interp(t_out, t_src, flat[:, j]) for j in range(21)], 1).reshape(
            -1, 7, 3
        )
        corner = np.array(
            [rig.pose(markers=m, neutral=rec.vertices[0])[rig.mesh.anchors[1]] for m in at_fps]
        )
        x, y, _ = view.camera.project(corner)
        expected = np.stack([x, y], 1) / getattr(view, "supersample", SUPERSAMPLE)
        grey = frames.astype(float).mean(axis=3)
        tracked = follow_patch(grey, *expected[0])
        move, seen = expected - expected[0], tracked - tracked[0]
        assert len(frames) > 20 and np.hypot(*move.T).max() > 6  # it travels several pixels
        for k in range(2):
            assert np.corrcoef(seen[:, k], move[:, k])[0, 1] > 0.95, (spec.stimulus, k)
        assert np.abs(seen - move).max() < 1.6, spec.stimulus
        tracks[spec.stimulus] = (seen, move)
    # The two conditions' corners part ways as their curves do.
    (a, ea), (b, eb) = tracks["SN-TN"], tracks["SL-TL"]
    n = min(len(a), len(b))
    assert np.abs(ea[:n] - eb[:n]).max() > 1.0
    assert np.corrcoef((a[:n] - b[:n]).ravel(), (ea[:n] - eb[:n]).ravel())[0, 1] > 0.8


@pytest.mark.parametrize("name", sorted(CHARACTERS_3D))
def test_each_character_has_its_own_face(name: str) -> None:
    others = [n for n in CHARACTERS_3D if n != name]
    mine = mesh_face(name, 120, 160).draw(np.zeros((7, 3)))
    for other in others:
        theirs = mesh_face(other, 120, 160).draw(np.zeros((7, 3)))
        assert np.abs(mine.astype(int) - theirs).mean() > 3, other


# --- make.render and the command line ---------------------------------------------------------


def test_render_key_is_checked_and_schematic_stays_the_default(tmp_path: Path) -> None:
    base = {"model": "blink", "profile": "SL", "duration_frames": 7}
    specs = [
        ClipSpec("plain", "plain.mp4", {}, base),
        ClipSpec("schematic", "schematic.mp4", {}, {**base, "render": "schematic"}),
    ]
    rows = build_clips(specs, tmp_path, width=64, height=48, progress=False)
    with rows.open(newline="") as fh:
        sha = {r["stimulus"]: r["sha256"] for r in csv.DictReader(fh)}
    assert sha["plain"] == sha["schematic"]
    with pytest.raises(ValueError, match="'render'"):
        build_clips([ClipSpec("x", "x.mp4", {}, {**base, "render": "ray"})], tmp_path / "bad")
    same = use_renderer([ClipSpec("s", "s.mp4", {}, {**base, "render": "schematic"})], "mesh")
    assert same[0].make["render"] == "schematic"  # a stimulus's own choice wins


@pytest.mark.slow
def test_cli_build_render_mesh_switches_a_design_without_editing_its_rows(tmp_path: Path) -> None:
    (tmp_path / "m.csv").write_text(
        "id,file,kind,make.model,make.profile,make.duration_frames,make.character,"
        "make.smile_type,make.sample,make.actor,make.head_motion,make.blinks,make.lead_ms,"
        "make.tail_ms\n"
        "b1,b1.mp4,blink,blink,SL,7,cartoon,,,,,,,\n"
        "s1,s1.mp4,smile,smile,,,SD,posed,2,SD,without,none,0,0\n"
    )
    (tmp_path / "m.yaml").write_text(
        textwrap.dedent(
            """\
            slug: mesh-check
            title: Mesh check
            consent: ok
            instructions: ok
            completion_code: X1
            scale: {type: likert, points: 7, anchors: {1: a, 7: b}}
            factors:
              - {name: kind, levels: [blink, smile]}
            stimuli_file: m.csv
            clips: {dir: clips, fps: 30, width: 96, height: 72}
            """
        )
    )
    run = subprocess.run(
        [sys.executable, "-m", "perceptlab", "stimuli", "build", "--quiet", "--render", "mesh",
         str(tmp_path / "m.yaml")],
        cwd=ROOT, capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert run.returncode == 0, run.stderr
    blink = _decode(tmp_path / "clips" / "b1.mp4")[0].astype(int)
    to_mesh = np.abs(blink - MeshEyes("cartoon", 72, 96).base_u8).mean()
    to_schematic = np.abs(blink - EyeRegion(character("cartoon"), 72, 96).base_u8).mean()
    assert to_mesh < 5 and to_schematic > 4 * to_mesh  # the mesh view, up to the codec
    smile = _decode(tmp_path / "clips" / "s1.mp4")[0].astype(int)
    rest = mesh_face("SD", 72, 96).draw(np.zeros((7, 3)))
    assert np.abs(smile - rest).mean() < 5
