"""`perceptlab stimuli sheet`: one row per character of a design, its four frames drawn by the
clips' own views, labelled, as a PNG any reader opens; errors name the file and the key."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from helpers.paths import EXPERIMENTS
from matplotlib import image
from perceptlab.server.cli import main
from perceptlab.stimuli.models.blinks import lower_lid
from perceptlab.stimuli.pipeline.build import ClipSpec
from perceptlab.stimuli.pipeline.sheet import (
    BACKGROUND,
    FRAMES,
    SheetFace,
    contact_sheet,
    face_frames,
    png_bytes,
    sheet_faces,
    text_mask,
    write_png,
)
from perceptlab.stimuli.pipeline.smile_clip import character_blendshapes
from perceptlab.stimuli.schematic.face import EyeRegion, character
from perceptlab.stimuli.schematic.head import SmileFace

W, H = 64, 48


def _specs() -> list[ClipSpec]:
    return [
        ClipSpec("b1", "b1.mp4", {}, {"model": "blink", "character": "cartoon"}),
        ClipSpec("b2", "b2.mp4", {}, {"model": "blink", "character": "cartoon", "exemplar": 2}),
        ClipSpec("b3", "b3.mp4", {}, {"model": "blink"}),  # photoreal, the blink default
        ClipSpec("s1", "s1.mp4", {}, {"model": "smile", "character": "CP"}),
        ClipSpec("s2", "s2.mp4", {}, {"model": "smile", "render": "mesh"}),  # SD, the default
        ClipSpec("p1", "p1.mp4", {}, {}),  # a placeholder: no face
    ]


def _find(sheet: np.ndarray, tile: np.ndarray) -> list[tuple[int, int]]:
    """Every (row, column) where ``tile`` lies in ``sheet`` pixel for pixel."""
    h, w, _ = tile.shape
    rows, cols = sheet.shape[0] - h + 1, sheet.shape[1] - w + 1
    if rows < 1 or cols < 1:
        return []
    # candidates: the corners and the centre of the tile all match (a few vectorised compares)
    hit = np.ones((rows, cols), bool)
    for y, x in ((0, 0), (h // 2, w // 2), (h - 1, w - 1), (0, w - 1), (h - 1, 0)):
        hit &= np.all(sheet[y : y + rows, x : x + cols] == tile[y, x], axis=2)
    return [
        (int(y), int(x))
        for y, x in zip(*np.nonzero(hit), strict=True)
        if np.array_equal(sheet[y : y + h, x : x + w], tile)
    ]


def test_rows_are_each_character_in_its_view_and_renderer_once_in_first_seen_order() -> None:
    faces = sheet_faces(_specs())
    assert faces == [
        SheetFace("cartoon", "blink", "schematic"),
        SheetFace("photoreal", "blink", "schematic"),
        SheetFace("CP", "smile", "schematic"),
        SheetFace("SD", "smile", "mesh"),
    ]
    # --render sets the clips that name no renderer, as `stimuli build --render` does
    assert [f.render for f in sheet_faces(_specs(), "mesh")] == ["mesh"] * 4
    assert faces[0].title == "cartoon: eye region (blink clips), schematic renderer"


def test_a_blink_row_holds_the_eye_regions_frames_at_rest_mid_blink_and_closed() -> None:
    frames = face_frames(SheetFace("photoreal", "blink", "schematic"), W, H)
    assert [label for _, label in frames] == [
        "rest",
        "mid-blink (w = 0.5)",
        "closed (w = 1)",
        "no smile in blink clips",
    ]
    view = EyeRegion(character("photoreal"), H, W)
    for (frame, _), w in zip(frames[:3], (0.0, 0.5, 1.0), strict=True):
        dy, dx = lower_lid(np.array([w]), "both")  # the photoreal rig moves it both ways
        assert frame is not None and np.array_equal(frame, view.draw(w, dy[0], dx[0]))
    assert not np.array_equal(frames[0][0], frames[2][0])  # the blink shows
    assert frames[3][0] is None  # the schematic renderer draws no whole head of photoreal


def test_a_smile_row_holds_the_heads_frames_and_its_own_peak() -> None:
    frames = face_frames(SheetFace("KB", "smile", "schematic"), W, H)
    assert [label for _, label in frames] == [f for f in FRAMES[:1]] + [
        "mid-blink (w = 0.5)",
        "closed (w = 1)",
        "smile peak",
    ]
    neutral, peak = character_blendshapes("KB")
    view = SmileFace(character("KB"), H, W)
    assert np.array_equal(frames[0][0], view.draw(neutral, 0.0, neutral=neutral, weight=0.0))
    assert np.array_equal(frames[2][0], view.draw(neutral, 1.0, neutral=neutral, weight=0.0))
    assert np.array_equal(frames[3][0], view.draw(peak, 0.0, neutral=neutral, weight=1.0))
    assert not np.array_equal(frames[0][0], frames[3][0])


def test_the_sheet_places_every_frame_in_a_grid_under_its_row_label() -> None:
    specs = _specs()[:4]  # schematic only: cartoon, photoreal, CP
    sheet = contact_sheet(specs, width=W, height=H, title="a design")
    faces = sheet_faces(specs)
    spots = []
    for r, face in enumerate(faces):
        for k, (frame, _) in enumerate(face_frames(face, W, H)):
            if frame is None:
                continue
            found = _find(sheet, frame)
            assert found, f"{face.character}'s frame {k} is not on the sheet"
            spots.append((r, k, found))
    # one grid: a column's frames share their x, a row's their y; rows go down, columns right
    xs = {k: {x for _, k2, f in spots if k2 == k for _, x in f} for k in range(4)}
    ys = {r: {y for r2, _, f in spots if r2 == r for y, _ in f} for r in range(len(faces))}
    assert all(len(v) == 1 for v in ys.values()), ys
    assert sorted(min(v) for v in xs.values()) == [min(v) for v in xs.values()]
    assert sorted(min(v) for v in ys.values()) == [min(v) for v in ys.values()]
    # text is drawn: the label bands hold ink darker than the background
    label_band = sheet[: min(ys[0]), :]
    assert label_band.min() < BACKGROUND - 100


@pytest.mark.slow  # builds a character's mesh views
def test_a_blink_row_in_the_mesh_renderer_shows_the_whole_head_at_rest() -> None:
    frames = face_frames(SheetFace("cartoon", "blink", "mesh"), W, H)
    assert frames[3][1] == "whole head (no smile)"
    head = frames[3][0]
    assert head is not None and head.shape == (H, W, 3)
    assert not np.array_equal(head, frames[0][0])  # another view than the eye region's


def test_labels_are_glyphs_of_the_shipped_font() -> None:
    mask, below = text_mask("mid-blink", 14)
    assert mask.shape[0] >= 10 and mask.shape[1] > 40 and mask.max() == 1.0
    assert below == 0  # no glyph below the baseline
    deep, below = text_mask("smile peak", 14)
    assert 0 < below < deep.shape[0]  # p's descender
    wide, _ = text_mask("mid-blink (w = 0.5)", 14)
    assert wide.shape[1] > mask.shape[1]


def test_png_is_read_back_by_another_reader_pixel_for_pixel(tmp_path: Path) -> None:
    rng = np.random.default_rng(3)
    rgb = rng.integers(0, 256, size=(17, 23, 3), dtype=np.uint8)
    path = write_png(tmp_path / "x.png", rgb)
    back = image.imread(path)  # Pillow's decoder, floats in 0..1
    assert back.shape == rgb.shape
    assert np.array_equal(np.round(back * 255).astype(np.uint8), rgb)
    assert png_bytes(rgb) == path.read_bytes()
    with pytest.raises(ValueError, match="rows x columns x 3"):
        png_bytes(rgb[..., 0])


def test_the_same_design_gives_the_same_sheet_bytes() -> None:
    specs = _specs()[:4]
    one = png_bytes(contact_sheet(specs, width=W, height=H, title="t"))
    two = png_bytes(contact_sheet(specs, width=W, height=H, title="t"))
    assert one == two


def test_a_design_without_faces_and_an_unknown_character_are_said() -> None:
    with pytest.raises(ValueError, match="no clip shows a face"):
        sheet_faces([ClipSpec("p", "p.mp4", {}, {})])
    bad = ClipSpec("x7", "x7.mp4", {}, {"model": "blink", "character": "zed"})
    with pytest.raises(ValueError, match=r"stimulus 'x7': make key 'character'.*unknown 'zed'"):
        sheet_faces([bad])
    smile = ClipSpec("s", "s.mp4", {}, {"model": "smile", "character": "photoreal"})
    with pytest.raises(ValueError, match=r"stimulus 's': make key 'character'.*has no head"):
        sheet_faces([smile])
    with pytest.raises(ValueError, match="render"):
        sheet_faces(_specs(), "clay")
    with pytest.raises(ValueError, match="at least 16"):
        contact_sheet(_specs(), width=8, height=8)


def test_cli_writes_the_sheet_of_a_thesis_design(tmp_path: Path, capsys) -> None:
    out = tmp_path / "sheet.png"
    design = EXPERIMENTS / "smile-model-characters.yaml"
    assert main(["stimuli", "sheet", str(design), "-o", str(out), "--size", f"{W}x{H}"]) == 0
    assert str(out) in capsys.readouterr().out
    sheet = np.round(image.imread(out) * 255).astype(np.uint8)
    # the design's three characters, one row each, in the schematic renderer its clips use
    specs = [
        ClipSpec(c, "x.mp4", {}, {"model": "smile", "character": c}) for c in ("SD", "KB", "CP")
    ]
    assert sheet.shape == contact_sheet(specs, width=W, height=H, title="t").shape
    for name in ("SD", "KB", "CP"):
        for frame, label in face_frames(SheetFace(name, "smile", "schematic"), W, H):
            assert frame is not None and _find(sheet, frame), f"{name} {label}"


def test_cli_names_the_yaml_error_position_and_the_unknown_character(
    tmp_path: Path, capsys
) -> None:
    bad = tmp_path / "bad.yaml"
    bad.write_text("slug: x\n  oops: [\n")
    assert main(["stimuli", "sheet", str(bad), "-o", str(tmp_path / "s.png")]) == 1
    assert f"{bad}:2:" in capsys.readouterr().err  # file, line and column
    text = (EXPERIMENTS / "blink-lower-lid.yaml").read_text()
    assert "stimuli_file: blink-lower-lid.csv" in text
    design = tmp_path / "zed.yaml"
    design.write_text(text.replace("stimuli_file: blink-lower-lid.csv", "stimuli_file: zed.csv"))
    rows = (EXPERIMENTS / "blink-lower-lid.csv").read_text().replace(",photoreal", ",zed")
    (tmp_path / "zed.csv").write_text(rows)
    assert main(["stimuli", "sheet", str(design), "-o", str(tmp_path / "s.png")]) == 1
    err = capsys.readouterr().err
    assert "make key 'character'" in err and "unknown 'zed'" in err
    assert not (tmp_path / "s.png").exists()
