"""The hm08 heads' mouth at a smile's peak: what the parted lips show, and where the lips end."""

from __future__ import annotations

import numpy as np
import pytest
from perceptlab.stimuli.mesh import parts as P
from perceptlab.stimuli.mesh.characters import character3d
from perceptlab.stimuli.mesh.raster import rasterize
from perceptlab.stimuli.mesh.views import mesh_face
from perceptlab.stimuli.pipeline.smile_clip import character_blendshapes

REALISTIC = ("SD", "KB", "photoreal")


def _peak(name: str):
    """The 640 × 480 smile view of ``name`` at its smile's peak: the view, the posed vertices,
    the frame, and the raster of the pose (which triangle each pixel shows)."""
    view = mesh_face(name, 480, 640)
    neutral, peak = character_blendshapes(name if name in ("SD", "KB") else "SD")
    frame = view.draw(peak, neutral=neutral)
    v = view.rig.pose(markers=peak, neutral=neutral)
    cam = view.camera
    raster = rasterize(*cam.project(v), view.mesh.triangles, cam.width, cam.height)
    assert view.supersample == 1  # pixels of the raster are the frame's pixels
    return view, v, frame, raster


def _near_mouth(view, raster) -> np.ndarray:
    """Per pixel of ``raster``: it shows front skin within 12 mm (at rest) of the mouth line."""
    mesh = view.mesh
    tv = mesh.triangles[raster.tri]
    sh = mesh.shape
    near = np.abs(mesh.rest[tv, 1].mean(1) - sh.mouth_y) < 12.0
    return (mesh.material[raster.tri] == P.SKIN) & (mesh.interior[tv].max(1) == 0) & near


@pytest.mark.slow
@pytest.mark.parametrize("name", ["SD", "KB", "photoreal", "CP", "cartoon"])
def test_the_parted_lips_show_a_dark_mouth_or_teeth_and_no_lip_pink(name: str) -> None:
    """Between the lips at the peak: no skin that spans the gap from one lip to the other (the
    pink sheet the upper lip's tubercle made when it followed the lower lip), and the pixels
    that are neither lip are dark or teeth."""
    view, _, frame, raster = _peak(name)
    mesh = view.mesh
    tv = mesh.triangles[raster.tri]
    side = mesh.side[tv]
    skin = mesh.material[raster.tri] == P.SKIN
    front = skin & (mesh.interior[tv].max(1) == 0)
    between = np.abs(mesh.rest[tv, 0]).max(1) < 0.8 * mesh.shape.mouth_half_width
    spans = front & between & _near_mouth(view, raster) & (side > 0).any(1) & (side < 0).any(1)
    assert spans.sum() == 0
    # The opening: teeth, tongue and the mouth bag's skin (whole triangles of it: the ones it
    # shares with the lips' fronts are mostly lip).
    mat = mesh.material[raster.tri]
    opening = (mat == P.TEETH) | (mat == P.MOUTH) | (skin & (mesh.interior[tv].min(1) > 0))
    px = frame.reshape(-1, 3)[raster.pix[opening]].astype(float)
    assert len(px) > 100, "the lips part"
    teeth = mesh.material[raster.tri[opening]] == P.TEETH
    look = character3d(name).look
    lips = np.asarray(look.lips, float)
    bright = px.max(axis=1)
    chroma = px / np.maximum(px.sum(1), 1)[:, None]
    pinkish = np.linalg.norm(chroma - lips / lips.sum(), axis=1) < 0.05
    lip_pink = pinkish & (bright > 0.6 * lips.max())  # as bright as the lips' paint: not shade
    assert lip_pink.mean() < 0.03, lip_pink.mean()
    if teeth.any():  # teeth read as teeth: light and nearly grey, not lips
        t = px[teeth]
        assert np.median(t.max(axis=1)) > 120
        assert np.median(t[:, 0] - t[:, 2]) < 40
    dark = bright[~teeth] < 0.55 * lips.max()
    assert dark.mean() > 0.8, dark.mean()


@pytest.mark.slow
@pytest.mark.parametrize("name", REALISTIC)
def test_the_upper_teeth_show_in_a_broad_smile(name: str) -> None:
    view, _, frame, raster = _peak(name)
    teeth = view.mesh.material[raster.tri] == P.TEETH
    px = frame.reshape(-1, 3)[raster.pix[teeth]].astype(float)
    assert len(px) > 150  # about 3 mm × 25 mm of incisors and canines at 2 px / mm
    assert np.percentile(px.max(axis=1), 90) > 170


@pytest.mark.slow
@pytest.mark.parametrize("name", REALISTIC)
def test_the_lips_paint_ends_at_the_mouth_corners(name: str) -> None:
    """At the peak, no pixel painted more lip than skin lies over 1 px beyond a corner anchor
    (the paint, per vertex, interpolated as the frame's is: shade in the corners' creases is
    reddish too and is not paint)."""
    view, v, _, raster = _peak(name)
    mesh = view.mesh
    x, _, _ = view.camera.project(v[mesh.anchors[:2]])
    look = character3d(name).look
    skin, lips = np.asarray(look.skin, float) / 255, np.asarray(look.lips, float) / 255
    towards = (view.paint.albedo - skin) @ (lips - skin) / ((lips - skin) ** 2).sum()
    painted = raster.interpolate(towards, mesh.triangles) > 0.5
    painted &= _near_mouth(view, raster)
    cols = raster.pix[painted] % view.camera.width + 0.5
    lo, hi = np.sort(x)
    assert len(cols) > 500
    assert cols.min() > lo - 1.0, (cols.min(), lo)
    assert cols.max() < hi + 1.0, (cols.max(), hi)
