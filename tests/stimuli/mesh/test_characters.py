"""Items 2 and 3 (drawing): the motion's source apart from the face, each character its own head,
the face drawn from 3-D vertex paths, the whole head in frame (Ch3 §3.2.4, Ch4 §4.3.3, Fig 4.9)."""

from __future__ import annotations

import numpy as np
import pytest
from perceptlab.stimuli.models.recordings import smile_data
from perceptlab.stimuli.models.smiles import condition
from perceptlab.stimuli.pipeline.render import MODELS
from perceptlab.stimuli.pipeline.smile_clip import character_blendshapes, data_blendshapes
from perceptlab.stimuli.schematic.face import character
from perceptlab.stimuli.schematic.head import HEADS, Pose, SmileFace, project

render_smile = MODELS["smile"]


@pytest.mark.slow
def test_each_character_has_its_own_blendshapes() -> None:
    sd, kb, cp = (character_blendshapes(name) for name in ("SD", "KB", "CP"))
    # SD and KB from their own recordings (Ch4 §4.3.2), CP sculpted (§4.3.3, Figure 4.9).
    assert np.array_equal(sd[0], data_blendshapes("SD")[0])
    assert np.array_equal(kb[0], data_blendshapes("KB")[0])
    first_kb = next(s for s in smile_data() if s.actor == "KB" and s.smile_type == "spontaneous")
    assert np.array_equal(kb[0], first_kb.vertices[0])
    assert HEADS["CP"].sculpted is not None and np.array_equal(cp[0], HEADS["CP"].sculpted[0])
    for a, b in ((sd, kb), (sd, cp), (kb, cp)):
        assert np.abs(a[0] - b[0]).max() > 1.0 and np.abs(a[1] - b[1]).max() > 1.0
    # CP's sculpted peak follows the heuristics of §4.4: corners up, mouth open.
    neutral, peak = cp
    assert np.all(peak[:2, 1] - neutral[:2, 1] > 5)
    assert (peak[2, 1] - peak[3, 1]) - (neutral[2, 1] - neutral[3, 1]) > 5


@pytest.mark.slow
def test_one_model_smile_on_three_faces_same_motion_different_geometry() -> None:
    clips = {
        name: render_smile(
            name,
            {"model": "smile", "smile_type": "model", "character": name, "sample": 4},
            fps=15,
            width=96,
            height=72,
        )
        for name in ("SD", "KB", "CP")
    }
    smile = [c.curve["smile"] for c in clips.values()]
    # The motion (SD's model sample 4) is the same: same interpolation function and head track.
    for other in smile[1:]:
        assert np.abs(other - smile[0]).max() < 1e-9
    pitch = [c.curve["head_pitch_deg"] for c in clips.values()]
    assert all(np.array_equal(p, pitch[0]) for p in pitch)
    # The faces are not recolourings of one drawing: their silhouettes differ.
    background = np.array(character("SD").background)
    masks = [np.any(c.frames[0] != background, axis=2) for c in clips.values()]
    for a, b in ((0, 1), (0, 2), (1, 2)):
        assert np.mean(masks[a] != masks[b]) > 0.02


def test_unknown_face_or_a_blink_character_for_a_smile_names_character() -> None:
    with pytest.raises(ValueError, match="'character'"):
        render_smile("x", {"character": "photoreal"}, fps=10, width=32, height=24)


def test_depth_reaches_the_image_so_sn_and_sl_differ_off_the_frontal_plane() -> None:
    rec = next(s for s in smile_data() if s.smile == "SD_s1")
    sn, sl = rec.vertices, condition(rec.vertices, "SL-TN")
    frontal = np.abs(sn[..., :2] - sl[..., :2]).max()
    flat = sn.copy()
    flat[..., 2] = sl[..., 2]  # the same paths without their depth difference
    pts = lambda v: project(v.reshape(-1, 3))[0].reshape(*v.shape[:2], 2)  # noqa: E731
    from_depth = np.abs(pts(sn) - pts(flat)).max()
    assert from_depth > 0.5  # mm in the image plane: the depth of the path shows
    assert np.abs(pts(sn) - pts(sl)).max() > frontal  # more than a frontal view could show


@pytest.mark.parametrize("name", sorted(HEADS))
@pytest.mark.parametrize("pitch", [(-3.0, -1.0), (0.0, 0.0), (16.0, 4.5)])
def test_the_whole_head_stays_in_frame_at_any_pitch(name: str, pitch: tuple[float, float]) -> None:
    # Up to the model's 12° + 3° at the peak plus noise (Ch4 §4.2.2); only the neck may leave
    # the frame, at the bottom.
    face = SmileFace(character(name), 120, 160)
    neutral, peak = character_blendshapes(name)
    img = face.draw(peak, 0.0, *pitch, neutral=neutral, weight=1.0)
    background = np.array(character(name).background)
    drawn = np.any(np.abs(img.astype(int) - background) > 2, axis=2)
    assert not drawn[:2].any(), "head cut off at the top"
    assert not drawn[:90, :2].any() and not drawn[:90, -2:].any(), "head cut off at a side"
    assert drawn[60].any()


def test_pitch_turns_the_head_back_about_the_neck() -> None:
    chin, tip = np.array([[0.0, -80.0, 5.0]]), np.array([[0.0, -30.0, 30.0]])
    assert Pose(12.0, 3.0).head(chin)[0, 2] < chin[0, 2]  # the head goes back about the sternum
    # and the chin-to-nose line turns by the sum of both joints' pitch
    f0, f1 = Pose().head(np.vstack([chin, tip])), Pose(12, 3).head(np.vstack([chin, tip]))
    ang = lambda p: np.degrees(np.arctan2(p[1, 2] - p[0, 2], p[1, 1] - p[0, 1]))  # noqa: E731
    assert ang(f0) - ang(f1) == pytest.approx(15.0, abs=1e-6)
