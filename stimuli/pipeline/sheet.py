"""A contact sheet of a design's faces: rest, mid-blink, closed and smile peak of each character.

A researcher looks at the faces of a study before running it: :func:`contact_sheet` draws one
row per character the design's face clips show, in the view those clips show it (the eye region
for ``model: blink`` clips, the whole head for ``model: smile`` clips) and with the renderer
they name (``make.render``, or the one given for the clips that name none, as
``perceptlab stimuli build --render`` does). Each row holds four frames:

``rest``
    blink 0, the neutral face.
``mid-blink``
    blink :data:`MID_BLINK` (the upper lid half way, the lower lid as the character's rig moves
    it at that closure, :func:`~.blinks.lower_lid`).
``closed``
    blink 1.
``smile peak``
    smile rows: the character's own peak blendshape (:func:`~.smile_clip.character_blendshapes`:
    SD's and KB's from their recordings, CP's sculpted), eyes open, no head pitch. Blink rows:
    a blink clip shows no mouth, so this tile shows the character's whole head at rest where the
    renderer has one (the mesh renderer), captioned ``whole head (no smile)``, else it is left
    empty and captioned ``no smile in blink clips``.

Each frame is drawn at the clips' size by the same views the build uses (:mod:`~.blink_clip`,
:mod:`~.smile_clip`), without motion blur. Labels are drawn with the DejaVu Sans font
matplotlib ships, through its FreeType wrapper, and the PNG is written with :mod:`zlib`: the
sheet's bytes depend on the design, the size and the renderer only.

Examples
--------
>>> from perceptlab.stimuli.pipeline.build import ClipSpec
>>> specs = [ClipSpec("b", "b.mp4", {}, {"model": "blink", "character": "cartoon"})]
>>> [(f.character, f.model, f.render) for f in sheet_faces(specs)]
[('cartoon', 'blink', 'schematic')]
>>> contact_sheet(specs, width=64, height=48).shape[2]
3
"""

from __future__ import annotations

import os
import struct
import zlib
from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np
from perceptlab.stimuli.pipeline.build import ClipSpec
from perceptlab.stimuli.pipeline.make_keys import choice, named

FRAMES = ("rest", "mid-blink", "closed", "smile peak")
"""The sheet's columns, left to right."""
MID_BLINK = 0.5
DEFAULT_CHARACTER = {"blink": "photoreal", "smile": "SD"}
"""The character a clip of each model shows when its ``make`` names none (:mod:`~.render`)."""
BACKGROUND = 238
INK = (25, 25, 30)
FAINT = (105, 105, 112)


@dataclass(frozen=True)
class SheetFace:
    """One row of the sheet: a character in the view, and with the renderer, its clips use."""

    character: str
    model: str
    """``blink`` (the eye region) or ``smile`` (the whole head)."""
    render: str
    """``schematic`` or ``mesh``."""

    @property
    def title(self) -> str:
        view = "eye region (blink clips)" if self.model == "blink" else "head (smile clips)"
        return f"{self.character}: {view}, {self.render} renderer"


def sheet_faces(specs: Sequence[ClipSpec], render: str | None = None) -> list[SheetFace]:
    """The rows of a sheet: each (character, model, renderer) the face clips of ``specs`` show,
    in first-seen order.

    Parameters
    ----------
    specs : Sequence[ClipSpec]
        A design's clips; placeholders and videos of your own have no face and are passed over.
    render : str, optional
        The renderer of the clips whose ``make`` names none (default: ``schematic``, as a build).

    Raises
    ------
    ValueError
        Naming the stimulus and its ``make`` key for an unknown character or renderer (or a
        smile clip's character without a head), or saying that no clip shows a face.
    """
    from perceptlab.stimuli.mesh.views import RENDERERS
    from perceptlab.stimuli.schematic.face import character
    from perceptlab.stimuli.schematic.head import head_shape

    if render is not None:
        choice("--render", "render", render, RENDERERS)
    found: dict[tuple[str, str, str], SheetFace] = {}
    for spec in specs:
        model = str(spec.make.get("model", "placeholder"))
        if model not in DEFAULT_CHARACTER:
            continue
        name = str(spec.make.get("character", DEFAULT_CHARACTER[model]))
        try:
            character(name)
            if model == "smile":
                head_shape(name)
        except ValueError as exc:
            raise ValueError(named(spec.stimulus, "character", exc)) from exc
        how = choice(
            spec.stimulus, "render", spec.make.get("render", render or "schematic"), RENDERERS
        )
        found.setdefault((name, model, how), SheetFace(name, model, how))
    if not found:
        raise ValueError(
            "stimuli: no clip shows a face (a contact sheet needs clips of make.model blink or "
            "smile; placeholders and videos of your own have none)"
        )
    return list(found.values())


def face_frames(face: SheetFace, width: int, height: int) -> list[tuple[np.ndarray | None, str]]:
    """The four frames of a row (``uint8`` RGB, ``height`` × ``width``) and their captions; a
    frame is ``None`` where the view has nothing to show (a blink row's smile in the schematic
    renderer)."""
    if face.model == "blink":
        return _blink_frames(face, width, height)
    return _smile_frames(face, width, height)


def _blink_frames(face: SheetFace, width: int, height: int) -> list[tuple[np.ndarray | None, str]]:
    from perceptlab.stimuli.mesh.views import mesh_eyes, mesh_face
    from perceptlab.stimuli.models.blinks import lower_lid
    from perceptlab.stimuli.schematic.face import EyeRegion, character

    char = character(face.character)
    motion = "both" if char.lower_lid_horizontal else "vertical"  # what the rig can do
    if face.render == "schematic":
        view = EyeRegion(char, height, width)
    else:
        view = mesh_eyes(char.name, height, width)
    out: list[tuple[np.ndarray | None, str]] = []
    for w, label in (
        (0.0, FRAMES[0]),
        (MID_BLINK, f"{FRAMES[1]} (w = {MID_BLINK:g})"),
        (1.0, f"{FRAMES[2]} (w = 1)"),
    ):
        dy, dx = lower_lid(np.array([w]), motion)
        out.append((view.draw(w, float(dy[0]), float(dx[0])), label))
    if face.render == "mesh":
        try:
            head = mesh_face(char.name, height, width).draw(np.zeros((7, 3)))
        except ValueError:  # a blink character the renderer has no whole head of
            head = None
        if head is not None:
            out.append((head, "whole head (no smile)"))
            return out
    out.append((None, "no smile in blink clips"))
    return out


def _smile_frames(face: SheetFace, width: int, height: int) -> list[tuple[np.ndarray | None, str]]:
    from perceptlab.stimuli.mesh.views import mesh_face
    from perceptlab.stimuli.pipeline.smile_clip import character_blendshapes
    from perceptlab.stimuli.schematic.face import character
    from perceptlab.stimuli.schematic.head import SmileFace

    char = character(face.character)
    neutral, peak = character_blendshapes(char.name)
    view = (
        SmileFace(char, height, width)
        if face.render == "schematic"
        else mesh_face(char.name, height, width)
    )
    poses = (
        (neutral, 0.0, 0.0, FRAMES[0]),
        (neutral, MID_BLINK, 0.0, f"{FRAMES[1]} (w = {MID_BLINK:g})"),
        (neutral, 1.0, 0.0, f"{FRAMES[2]} (w = 1)"),
        (peak, 0.0, 1.0, FRAMES[3]),
    )
    return [
        (view.draw(v, blink, 0.0, 0.0, neutral=neutral, weight=weight), label)
        for v, blink, weight, label in poses
    ]


def contact_sheet(
    specs: Sequence[ClipSpec],
    *,
    width: int = 320,
    height: int = 240,
    render: str | None = None,
    title: str = "",
) -> np.ndarray:
    """The contact sheet of ``specs``'s faces as ``uint8`` RGB (module docstring).

    Parameters
    ----------
    specs : Sequence[ClipSpec]
        A design's clips (:func:`sheet_faces` picks the rows).
    width, height : int
        Each frame's size in pixels (the design's clip size, or a preview's).
    render : str, optional
        The renderer of the clips whose ``make`` names none.
    title : str
        A line at the top (the design's file and slug, say).

    Raises
    ------
    ValueError
        As :func:`sheet_faces`; also for a frame size under 16 pixels.
    """
    if min(width, height) < 16:
        raise ValueError(f"size: frames must be at least 16 x 16 pixels, got {width} x {height}")
    faces = sheet_faces(specs, render)
    px = int(np.clip(round(height / 16), 11, 24))  # caption size: readable beside the frame
    gap = max(4, px // 2)
    line = int(round(1.5 * px))
    cols = len(FRAMES)
    sheet_w = gap + cols * (width + gap)
    row_h = line + height + line + gap
    head = line + gap if title else 0
    sheet = np.full((head + gap + len(faces) * row_h, sheet_w, 3), BACKGROUND, np.uint8)
    if title:
        _text(sheet, title, gap, gap + line - px // 3, px, INK)
    y = head + gap
    for face in faces:
        _text(sheet, face.title, gap, y + line - px // 3, px, INK)
        for k, (frame, label) in enumerate(face_frames(face, width, height)):
            x = gap + k * (width + gap)
            top = y + line
            if frame is None:
                sheet[top : top + height, x : x + width] = BACKGROUND - 14
            else:
                sheet[top : top + height, x : x + width] = frame
            _text(
                sheet,
                label,
                x,
                top + height + line - px // 3,
                px,
                INK if frame is not None else FAINT,
            )
        y += row_h
    return sheet


@lru_cache(maxsize=1)
def _font():  # type: ignore[no-untyped-def]
    """The DejaVu Sans face matplotlib ships (the same glyphs on every machine)."""
    import matplotlib
    from matplotlib import ft2font

    return ft2font.FT2Font(
        str(Path(matplotlib.get_data_path()) / "fonts" / "ttf" / "DejaVuSans.ttf")
    )


def text_mask(text: str, px: int) -> tuple[np.ndarray, int]:
    """Coverage (0…1, float32, rows × columns) of ``text`` at ``px`` pixels per em, and the
    number of its rows below the baseline."""
    font = _font()
    font.clear()
    font.set_size(px, 72)  # points at 72 dpi: px pixels per em
    font.set_text(text, 0.0)
    font.draw_glyphs_to_bitmap(antialiased=True)
    mask = np.asarray(font.get_image(), dtype=np.float32) / 255.0
    return mask, int(np.ceil(font.get_descent() / 64))


def _text(
    img: np.ndarray, text: str, x: int, baseline: int, px: int, colour: tuple[int, ...]
) -> None:
    """Blend ``text`` into ``img`` with its left edge at column ``x`` and its baseline at row
    ``baseline``; what falls outside ``img`` is cut off."""
    mask, below = text_mask(text, px)
    top = baseline + below - mask.shape[0]
    y0, x0 = max(top, 0), max(x, 0)
    y1, x1 = min(top + mask.shape[0], img.shape[0]), min(x + mask.shape[1], img.shape[1])
    if y1 <= y0 or x1 <= x0:
        return
    a = mask[y0 - top : y1 - top, x0 - x : x1 - x, None]
    region = img[y0:y1, x0:x1].astype(np.float32)
    ink = np.asarray(colour, dtype=np.float32)
    img[y0:y1, x0:x1] = np.clip(region + a * (ink - region) + 0.5, 0, 255).astype(np.uint8)


def png_bytes(rgb: np.ndarray) -> bytes:
    """An 8-bit RGB PNG of ``rgb`` (rows × columns × 3 ``uint8``), no metadata."""
    rgb = np.ascontiguousarray(rgb, dtype=np.uint8)
    if rgb.ndim != 3 or rgb.shape[2] != 3:
        raise ValueError(f"image: expected rows x columns x 3, got shape {rgb.shape}")
    h, w, _ = rgb.shape
    raw = np.concatenate([np.zeros((h, 1), np.uint8), rgb.reshape(h, 3 * w)], axis=1)  # filter 0

    def chunk(tag: bytes, data: bytes) -> bytes:
        crc = zlib.crc32(tag + data) & 0xFFFFFFFF
        return struct.pack(">I", len(data)) + tag + data + struct.pack(">I", crc)

    header = struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0)  # 8-bit truecolour, no interlace
    return (
        b"\x89PNG\r\n\x1a\n"
        + chunk(b"IHDR", header)
        + chunk(b"IDAT", zlib.compress(raw.tobytes(), 9))
        + chunk(b"IEND", b"")
    )


def write_png(path: Path, rgb: np.ndarray) -> Path:
    """Write ``rgb`` as a PNG at ``path``, atomically (a temporary file renamed into place)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp{os.getpid()}")
    tmp.write_bytes(png_bytes(rgb))
    os.replace(tmp, path)
    return path
