"""The mesh faces do what their curves say: the visible eyeball shrinks as the blink curve
closes the lids, the rendered mouth corners move as the smile curve says, a smile's SN/SL/TN/TL
clips differ exactly where their vertex curves do, and a build gives the same bytes every time
and on any number of workers.

Measures
--------
- Visible eyeball: the pixels whose nearest surface is an eyeball (the renderer's material
  buffer, :meth:`~perceptlab.stimuli.mesh.views.MeshEyes.render`, at the supersampled size,
  counted in frame pixels), for the pose of each frame of a blink clip rendered with
  ``blur: none`` (so each frame is the point sample its curve row gives). The clip's frames are
  checked to be the view's frames of those poses, and their pixels to change as the lids do.
- Mouth corners: each corner's 11 × 11 pixel patch of the clip's first (neutral) frame tracked
  through the clip's frames by the least sum of squared differences over whole-pixel shifts,
  refined to sub-pixel by a parabola through the neighbouring sums (``helpers.tracking``). The
  patch is centred where the rig's mouth-corner anchors project at rest (only to place the
  patch; the displacement is read from the frames alone).

The thresholds are stated beside each assertion: a correlation of at least 0.95 with the curve
(Pearson's r over the clip's frames), monotone within 1 % of the open eye's area.
"""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest
from helpers.tracking import track_patch
from perceptlab.stimuli.mesh.eye_shading import EyeState
from perceptlab.stimuli.mesh.parts import EYE
from perceptlab.stimuli.mesh.views import SUPERSAMPLE, mesh_eyes, mesh_face
from perceptlab.stimuli.pipeline.blink_clip import render_blink
from perceptlab.stimuli.pipeline.smile_clip import _motion, character_blendshapes, render_smile

R_MIN = 0.95  # Pearson's r of a measure with its curve over one clip


def _eyeball_pixels(view, blink: float, dy: float = 0.0, dx: float = 0.0) -> float:
    """Frame pixels showing an eyeball in the pose of one blink state (material buffer)."""
    v = view.rig.pose(blink=blink, lower_dy=dy, lower_dx=dx)
    _, _, ids = view.render(v, EyeState(blink, dy, dx))
    factor = getattr(view, "supersample", SUPERSAMPLE)  # a smile view of 400+ rows has none
    return float((np.asarray(ids) == EYE).sum()) / factor**2


def _check_follows(w: np.ndarray, area: np.ndarray, what: str) -> None:
    """Visible eyeball ``area`` against closure ``w``: full when open, none when closed,
    monotone, correlated with 1 - w."""
    open_area = area[w == 0].mean()
    assert open_area > 50, f"{what}: only {open_area:.0f} eyeball pixels with the eyes open"
    assert area.max() <= open_area * 1.01, f"{what}: more eyeball than when open"
    assert area[w == w.max()].max() <= 0.005 * open_area, f"{what}: eyeball shows when closed"
    order = np.argsort(w, kind="stable")
    rises = np.diff(area[order])[np.diff(w[order]) > 0]
    assert rises.max(initial=0.0) <= 0.01 * open_area, f"{what}: not monotone in w"
    r = np.corrcoef(area, 1.0 - w)[0, 1]
    assert r > R_MIN, f"{what}: r(eyeball, 1 - w) = {r:.3f}"


@pytest.mark.slow  # some 15 whole renders of the eye region and a clip
@pytest.mark.parametrize("name", ["photoreal", "cartoon"])
def test_visible_eyeball_follows_the_blink_curve_in_the_blink_view(name: str) -> None:
    w_px, h_px = 96, 72
    make = {"model": "blink", "render": "mesh", "blur": "none", "duration_frames": 13}
    clip = render_blink("b", {**make, "character": name}, fps=30, width=w_px, height=h_px)
    w, dy, dx = (clip.curve[c] for c in ("blink", "lower_lid_dy", "lower_lid_dx"))
    assert w.max() == 1.0 and w.min() == 0.0  # a fully closing blink (FC)
    view = mesh_eyes(name, h_px, w_px)
    for k in range(len(w)):  # the clip's frames are the view's frames of the curve's states
        assert np.array_equal(clip.frames[k], view.draw(w[k], dy[k], dx[k])), f"frame {k}"
    states = list(zip(w, dy, dx, strict=True))
    pixels = {s: _eyeball_pixels(view, *s) for s in dict.fromkeys(states)}  # each state once
    area = np.array([pixels[s] for s in states])
    _check_follows(w, area, name)
    # and the drawn frames change as the lids cover the eye: pixels unlike the open frame
    changed = (np.abs(clip.frames.astype(int) - clip.frames[0]).max(axis=3) > 24).sum(axis=(1, 2))
    assert changed[w == 0].max() == 0
    r = np.corrcoef(changed, w)[0, 1]
    assert r > R_MIN, f"{name}: r(changed pixels, w) = {r:.3f}"


@pytest.mark.slow  # the whole head rendered in seven poses
def test_visible_eyeball_follows_the_blink_channel_in_the_smile_view() -> None:
    view = mesh_face("SD", 144, 192)  # the eyes are small in the whole head's view
    w = np.array([0.0, 0.15, 0.35, 0.55, 0.75, 1.0, 0.45, 0.0])
    pixels = {b: _eyeball_pixels(view, b) for b in dict.fromkeys(w)}
    area = np.array([pixels[b] for b in w])
    _check_follows(w, area, "SD, smile view")
    neutral, _ = character_blendshapes("SD")
    frames = [view.draw(neutral, b, neutral=neutral) for b in (0.0, 1.0, 0.0)]
    assert not np.array_equal(frames[0], frames[1]) and np.array_equal(frames[0], frames[2])


@pytest.mark.slow  # about 25 frames of the whole head at 192 x 144
def test_rendered_mouth_corners_follow_the_smile_curve() -> None:
    w_px, h_px = 192, 144
    make = {
        "model": "smile",
        "render": "mesh",
        "smile_type": "model",
        "character": "SD",
        "blinks": "none",
        "head_motion": "without",
        "lead_ms": 200,
        "tail_ms": 0,
    }
    clip = render_smile("s", make, fps=6, width=w_px, height=h_px)
    smile = clip.curve["smile"]
    assert smile.max() > 0.99 and abs(smile[0]) < 1e-9
    view = mesh_face("SD", h_px, w_px)
    x, y, _ = view.camera.project(view.rig.anchor_positions(view.mesh.vertices))
    grey = clip.frames.astype(float).mean(axis=3)
    for corner in (0, 1):  # mouth_r, mouth_l (the markers' order)
        factor = getattr(view, "supersample", SUPERSAMPLE)
        cx, cy = x[corner] / factor, y[corner] / factor
        moved = np.array([track_patch(grey[0], g, cx, cy) for g in grey])
        size = np.hypot(*moved.T)
        assert size[smile < 1e-6].max() < 0.3, f"corner {corner} moves at rest"
        assert size.max() > 1.5, f"corner {corner}: {size.max():.2f} px at most"
        r = np.corrcoef(size, smile)[0, 1]
        assert r > R_MIN, f"corner {corner}: r(displacement, smile) = {r:.3f}"
        # the corner goes the way its marker does: up (rows decrease) as the smile rises
        assert moved[int(np.argmax(smile)), 1] < -0.5


@pytest.mark.slow  # four clips of the whole head
def test_a_smiles_four_versions_differ_only_where_their_vertex_curves_do() -> None:
    w_px, h_px, fps, lead = 64, 48, 10, 2
    base = {
        "model": "smile",
        "render": "mesh",
        "smile_type": "spontaneous",
        "character": "SD",
        "sample": 1,
        "lead_ms": 1000 * lead // fps,
        "tail_ms": 1000 * lead // fps,
    }
    clips, shown = {}, {}
    for space in ("nonlinear", "linear"):
        for time in ("nonlinear", "linear"):
            make = {**base, "space": space, "time": time}
            key = f"S{space[0].upper()}-T{time[0].upper()}"
            clips[key] = render_smile(key, make, fps=fps, width=w_px, height=h_px)
            v = _motion(key, make, fps, "spontaneous", "SD", 0)[0]
            shown[key] = np.concatenate([np.repeat(v[:1], lead, 0), v, np.repeat(v[-1:], lead, 0)])
    ref = "SN-TN"
    for key in ("SN-TL", "SL-TN", "SL-TL"):
        a, b = clips[ref], clips[key]
        assert len(a.frames) == len(b.frames) == len(shown[key])
        # head motion and blinks are the recording's, shared by its four versions
        for channel in ("blink", "head_pitch_deg", "neck_lower_deg", "neck_upper_deg"):
            assert np.array_equal(a.curve[channel], b.curve[channel]), (key, channel)
        apart = np.abs(shown[ref] - shown[key]).max(axis=(1, 2))
        same = np.array([np.array_equal(f, g) for f, g in zip(a.frames, b.frames, strict=True)])
        assert (apart == 0).sum() >= 2 * lead  # at least the held lead and tail
        assert same[apart == 0].all(), f"{key}: frames differ where the vertices do not"
        assert not same[apart > 0.1].any(), f"{key}: frames equal where vertices differ (> 0.1 mm)"


DESIGN = """\
slug: faces-bytes
title: Mesh clips, built twice
consent: Test consent.
scale: {type: likert, points: 7}
factors:
  - {name: kind, levels: [blink, smile]}
stimuli:
  - {id: b1, file: b1.mp4, levels: {kind: blink}, make: {model: blink, character: photoreal}}
  - id: b2
    file: b2.mp4
    levels: {kind: blink}
    make: {model: blink, character: cartoon, profile: SL-ease}
  - id: s1
    file: s1.mp4
    levels: {kind: smile}
    make: {model: smile, smile_type: model, character: KB, lead_ms: 0, tail_ms: 0}
clips: {dir: clips, fps: 10}
"""


@pytest.mark.slow  # three builds of three mesh clips through the command line
def test_a_mesh_build_gives_the_same_bytes_on_every_run_and_any_number_of_workers(
    tmp_path: Path,
) -> None:
    from perceptlab.server.cli import main

    design = tmp_path / "faces.yaml"
    design.write_text(DESIGN)
    built = {}
    for run, jobs in (("first", "1"), ("again", "1"), ("two-workers", "2")):
        argv = ["stimuli", "build", str(design), "--render", "mesh", "--quiet", "--size", "64x48"]
        assert main([*argv, "--jobs", jobs]) == 0
        shutil.move(tmp_path / "clips", tmp_path / run)
        built[run] = {p.name: p.read_bytes() for p in sorted((tmp_path / run).iterdir())}
    assert {"b1.mp4", "b2.mp4", "s1.mp4", "b1.csv", "manifest.csv"} <= set(built["first"])
    assert built["again"] == built["first"]
    assert built["two-workers"] == built["first"]
