"""Schematic characters drawn with numpy: colours, drawing primitives, the blink eye region.

Each drawing is a pure function of the frame's channel values (blink, lower-lid offsets) and of a
:class:`Character`, so equal values give equal images: the renderer caches frames, and motion
blur is an exact average of sub-frames. The smile characters' heads are in :mod:`~.head`.

Notes
-----
Coordinates are in face units (eye region: fractions of the frame height; smile head: mm in the
image plane), mapped to pixels once per face. Every element is painted only inside its bounding
box, with a one-pixel linear ramp on a signed distance for anti-aliasing, which keeps sub-pixel
lid motion visible.

The eyelids are the two-blendshape rig of the thesis (Ch1 eq. 1.1): the upper-lid margin is
``(1 - w) · open + w · closed`` with ``w`` the blink channel (0 open, 1 closed) and ``closed`` the
lower-lid line.

Examples
--------
>>> face = EyeRegion(CHARACTERS["photoreal"], 240, 320)
>>> face.draw(blink=0.0).shape
(240, 320, 3)
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass, replace

import numpy as np

SMILE_VERTICES = ("mouth_r", "mouth_l", "lip_upper", "lip_lower", "cheek_r", "cheek_l", "chin")
"""The vertices a smile face is drawn from (mm, x to the viewer's right, y up, z to the camera)."""


@dataclass(frozen=True)
class Character:
    """Colours (RGB 0–255) and proportions of a schematic character."""

    name: str
    skin: tuple[int, int, int] = (226, 187, 160)
    lid: tuple[int, int, int] = (205, 160, 135)
    iris: tuple[int, int, int] = (86, 110, 70)
    sclera: tuple[int, int, int] = (245, 242, 236)
    line: tuple[int, int, int] = (70, 40, 35)
    brow: tuple[int, int, int] = (90, 60, 45)
    mouth: tuple[int, int, int] = (170, 80, 80)
    cheek: tuple[int, int, int] = (215, 150, 135)
    background: tuple[int, int, int] = (60, 64, 72)
    eye_half_width: float = 0.24
    """Half the eye's width as a fraction of the inter-ocular distance (blink view)."""
    cartoon: bool = False
    lower_lid_horizontal: bool = True
    """Whether the rig can move the lower lid towards the nose (the cartoon cannot, §2.3.3)."""


CHARACTERS: dict[str, Character] = {
    "photoreal": Character("photoreal"),
    "cartoon": Character(
        "cartoon",
        skin=(250, 214, 170),
        lid=(240, 196, 150),
        iris=(40, 90, 170),
        sclera=(255, 255, 255),
        line=(20, 20, 30),
        brow=(60, 40, 20),
        mouth=(200, 60, 70),
        cheek=(245, 160, 150),
        eye_half_width=0.27,
        cartoon=True,
        lower_lid_horizontal=False,
    ),
    "SD": Character(
        "SD", skin=(232, 196, 172), iris=(90, 70, 50), mouth=(185, 90, 95), brow=(110, 80, 60)
    ),
    "KB": Character(
        "KB", skin=(205, 160, 130), iris=(60, 80, 110), mouth=(160, 85, 80), brow=(60, 45, 35)
    ),
    "CP": Character(
        "CP",
        skin=(250, 214, 170),
        iris=(40, 90, 170),
        sclera=(255, 255, 255),
        line=(20, 20, 30),
        mouth=(200, 60, 70),
        cheek=(245, 160, 150),
        cartoon=True,
    ),
}
"""Built-in characters: blink characters (photoreal, cartoon) and smile characters (SD, KB, CP)."""


def character(name: str) -> Character:
    """Return the built-in character ``name`` (``ValueError`` naming ``character`` if unknown)."""
    if name not in CHARACTERS:
        raise ValueError(f"character: unknown {name!r}; choose one of {sorted(CHARACTERS)}")
    return CHARACTERS[name]


def tinted(base: Character, key: str) -> Character:
    """``base`` with iris and skin tinted by a hash of ``key`` (tells placeholders apart)."""
    digest = hashlib.sha256(key.encode()).digest()
    iris = (digest[0] // 2 + 40, digest[1] // 2 + 40, digest[2] // 2 + 40)
    shift = (digest[3] % 40) - 20
    skin = tuple(int(np.clip(c + shift, 0, 255)) for c in base.skin)
    return replace(base, iris=iris, skin=skin)  # type: ignore[arg-type]


def ramp(distance: np.ndarray, px: float) -> np.ndarray:
    """Coverage in [0, 1] from a signed distance (positive inside), one-pixel ramp."""
    return np.clip(distance / px + 0.5, 0.0, 1.0)


def paint(img: np.ndarray, cover: np.ndarray, colour: tuple[int, int, int]) -> None:
    # Blend only the rows and columns the element touches: most elements are thin lines.
    rows = np.flatnonzero(cover.any(axis=1))
    if len(rows) == 0:
        return
    cols = np.flatnonzero(cover[rows[0] : rows[-1] + 1].any(axis=0))
    r, c = slice(rows[0], rows[-1] + 1), slice(cols[0], cols[-1] + 1)
    sub = img[r, c]
    sub += cover[r, c, None] * (np.asarray(colour, dtype=np.float32) - sub)


class Grid:
    """Pixel grid with a linear map from face units: ``col = ox + x·s``, ``row = oy − y·s``."""

    def __init__(self, height: int, width: int, scale: float, ox: float, oy: float) -> None:
        self.h, self.w, self.s, self.ox, self.oy = height, width, scale, ox, oy
        self.px = 1.0 / scale

    def box(
        self, x0: float, x1: float, y0: float, y1: float
    ) -> tuple[tuple[slice, slice], np.ndarray, np.ndarray]:
        """Slices and face-unit coordinates (X, Y) of the pixels covering a face-unit box."""
        c0 = int(np.clip(np.floor(self.ox + x0 * self.s) - 1, 0, self.w))
        c1 = int(np.clip(np.ceil(self.ox + x1 * self.s) + 2, 0, self.w))
        r0 = int(np.clip(np.floor(self.oy - y1 * self.s) - 1, 0, self.h))
        r1 = int(np.clip(np.ceil(self.oy - y0 * self.s) + 2, 0, self.h))
        cols = (np.arange(c0, c1, dtype=np.float32) + 0.5 - self.ox) / self.s
        rows = (self.oy - np.arange(r0, r1, dtype=np.float32) - 0.5) / self.s
        Y, X = np.meshgrid(rows, cols, indexing="ij")
        return (slice(r0, r1), slice(c0, c1)), X, Y


def draw_eye(
    img: np.ndarray,
    grid: Grid,
    c: Character,
    cx: float,
    cy: float,
    a: float,
    open_h: float,
    blink: float,
    lower_dy: float,
    lower_dx: float,
    nose: float,
) -> None:
    """Paint one eye (lids, sclera, iris) centred at (cx, cy), half-width ``a``.

    ``nose`` is +1 if the nose is to the right of this eye, -1 if to the left; ``lower_dx``
    moves the lower lid towards it. Units are the grid's face units, y up.
    """
    sl, X, Y = grid.box(cx - a * 1.1, cx + a * 1.1, cy - open_h * 1.2, cy + open_h * 1.7)
    sub = img[sl]
    if sub.size == 0:
        return
    px = grid.px
    u = (X - cx - nose * lower_dx * a * 0.15) / a
    bell = np.clip(1.0 - u * u, 0.0, None)
    lower = cy - open_h * 0.45 * bell + lower_dy * open_h * 0.25 * bell
    upper_open = cy + open_h * bell
    upper = upper_open + blink * (lower - upper_open)
    inside_x = ramp((1.0 - np.abs((X - cx) / a)) * a, px)
    eye = ramp(np.minimum(upper - Y, Y - lower), px) * inside_x
    paint(sub, eye, c.sclera)
    r = np.hypot(X - cx, Y - (cy + open_h * 0.1))
    paint(sub, ramp(open_h * 0.75 - r, px) * eye, c.iris)
    paint(sub, ramp(open_h * 0.3 - r, px) * eye, (15, 12, 12))
    # The lid skin above the margin follows it down, like the lid's blendshape.
    lid = ramp(np.minimum(Y - upper, (upper + open_h * 0.5) - Y), px)
    paint(sub, lid * inside_x * np.clip(bell * 4.0, 0.0, 1.0), c.lid)  # fades at the corners
    thick = px * (3.0 if c.cartoon else 1.6)
    paint(sub, ramp(thick - np.abs(Y - upper), px) * inside_x, c.line)
    paint(sub, 0.6 * ramp(thick * 0.5 - np.abs(Y - lower), px) * inside_x, c.line)


def draw_brow(
    img: np.ndarray, grid: Grid, c: Character, cx: float, cy: float, a: float, open_h: float
) -> None:
    """Paint the brow above an eye (static, so drawn once into a face's base image)."""
    sl, X, Y = grid.box(cx - a * 1.1, cx + a * 1.1, cy + open_h * 1.9, cy + open_h * 3.0)
    brow_y = cy + open_h * 2.3 + 0.3 * open_h * (1.0 - ((X - cx) / a) ** 2)
    inside_x = ramp((1.0 - np.abs((X - cx) / a)) * a, grid.px)
    paint(img[sl], ramp(open_h * 0.16 - np.abs(Y - brow_y), grid.px) * inside_x, c.brow)


INTEROCULAR_FRACTION = 0.44
"""Distance between the pupils in the blink view, as a fraction of the frame width."""

OPENING_PER_INTEROCULAR = 1.1 / 6.0
"""Maximum inter-eyelid distance over inter-ocular distance: 1.1 cm at 6 cm in the thesis's
setup (Ch2 §2.3, "the inter-ocular distance equals 6 cm and the maximum inter-eyelid distance
equals approximately 1.1 cm")."""


def clip_width_cm(interocular_cm: float = 6.0) -> float:
    """Physical clip width that shows the blink view's inter-ocular distance at ``interocular_cm``.

    Examples
    --------
    >>> round(clip_width_cm(), 2)
    13.64
    """
    return interocular_cm / INTEROCULAR_FRACTION


class EyeRegion:
    """Both eyes with upper and lower lids and brows: the blink stimuli's view (Ch2 §2.3).

    The pupils are :data:`INTEROCULAR_FRACTION` of the frame width apart and the open eye's
    inter-eyelid distance at its centre is :data:`OPENING_PER_INTEROCULAR` of that; a design
    shows the thesis's size with ``calibration: {clip_width_cm: 13.64}`` (:func:`clip_width_cm`).
    The two eyes are mirror images about the frame's vertical centre line, so the left one is
    drawn and mirrored (width must be even).
    """

    def __init__(self, char: Character, height: int, width: int) -> None:
        self.char = char
        self.grid = Grid(height, width, float(height), 0.0, float(height))
        aspect = width / height
        iod = INTEROCULAR_FRACTION * aspect  # in frame heights, the grid's unit
        self.cx = 0.5 * (aspect - iod)
        self.cy = 0.45
        self.a = char.eye_half_width * iod
        # draw_eye's opening at the centre is 1.45 × its open_h (0.45 below, 1 above the line)
        self.open_h = OPENING_PER_INTEROCULAR * iod / 1.45
        base = np.full((height, width, 3), char.skin, dtype=np.float32)
        draw_brow(base, self.grid, char, self.cx, self.cy, self.a, self.open_h)
        base[:, width - width // 2 :] = base[:, : width // 2][:, ::-1]
        self._base = base

        oh = self.open_h
        rows, _ = self.grid.box(0.0, 0.0, self.cy - oh * 1.2, self.cy + oh * 1.7)[0]
        self.rows = rows
        """Frame rows the eyes can change; everything else is the static base."""
        self.base_u8 = np.clip(base + 0.5, 0, 255).astype(np.uint8)

    def draw_strip(self, blink: float, lower_dy: float = 0.0, lower_dx: float = 0.0) -> np.ndarray:
        """The rows :attr:`rows` of a frame as float32 RGB (the only part a blink changes)."""
        if lower_dx and not self.char.lower_lid_horizontal:
            raise ValueError(f"lower_lid: {self.char.name} has no horizontal lower-lid motion")
        strip = self._base[self.rows].copy()
        grid = Grid(
            strip.shape[0], self.grid.w, self.grid.s, self.grid.ox, self.grid.oy - self.rows.start
        )
        draw_eye(
            strip,
            grid,
            self.char,
            self.cx,
            self.cy,
            self.a,
            self.open_h,
            blink,
            lower_dy,
            lower_dx,
            1.0,
        )
        half = self.grid.w // 2
        strip[:, self.grid.w - half :] = strip[:, :half][:, ::-1]
        return strip

    def draw(self, blink: float, lower_dy: float = 0.0, lower_dx: float = 0.0) -> np.ndarray:
        """One frame: ``uint8`` RGB. ``blink`` 0 open … 1 closed; lower-lid offsets in [0, 1].

        A horizontal offset on a character whose rig cannot move the lower lid sideways is an
        error (``lower_lid``), not silently dropped.
        """
        if lower_dx and not self.char.lower_lid_horizontal:
            raise ValueError(f"lower_lid: {self.char.name} has no horizontal lower-lid motion")
        img = self.base_u8.copy()
        strip = self.draw_strip(blink, lower_dy, lower_dx)
        img[self.rows] = np.clip(strip + 0.5, 0, 255).astype(np.uint8)
        return img
