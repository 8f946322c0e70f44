"""Schematic faces drawn with numpy: an eye region for blinks, a lower face for smiles.

Each drawing is a pure function of the frame's channel values (blink, lower-lid offsets, smile,
head pitch) and of a :class:`Character` (colours and proportions), so two frames with equal values
are equal images. That lets the renderer cache frames and lets motion blur be an exact average of
sub-frames.

Notes
-----
Geometry is in units of the frame height ``h`` so every size renders the same picture. Edges are
anti-aliased with a one-pixel linear ramp on a signed distance, which keeps sub-pixel lid motion
visible (a hard threshold would quantise a 9-frame blink into a few visible steps).

The eyelid model is the two-blendshape rig of the thesis (Ch1 eq. 1.1): the upper lid margin is
``(1 - w) * open + w * closed`` with ``w`` the blink channel, 0 = open and 1 = closed.

Examples
--------
>>> import numpy as np
>>> face = EyeRegion(CHARACTERS["photoreal"], 240, 320)
>>> face.draw(blink=0.0).shape
(240, 320, 3)
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass, replace

import numpy as np


@dataclass(frozen=True)
class Character:
    """Colours (RGB 0–255) and proportions of a schematic character.

    Attributes
    ----------
    name : str
        Identifier used in ``make["character"]``.
    skin, lid, iris, sclera, line, brow, mouth : tuple of int
        Colours.
    eye_width : float
        Half-width of each eye as a fraction of the frame width.
    eye_open : float
        Upper-lid height above the eye's centre line when open, as a fraction of the frame height.
    cartoon : bool
        Cartoon characters get thick outlines and flat shading.
    """

    name: str
    skin: tuple[int, int, int] = (226, 187, 160)
    lid: tuple[int, int, int] = (205, 160, 135)
    iris: tuple[int, int, int] = (86, 110, 70)
    sclera: tuple[int, int, int] = (245, 242, 236)
    line: tuple[int, int, int] = (70, 40, 35)
    brow: tuple[int, int, int] = (90, 60, 45)
    mouth: tuple[int, int, int] = (170, 80, 80)
    eye_width: float = 0.14
    eye_open: float = 0.11
    cartoon: bool = False


CHARACTERS: dict[str, Character] = {
    "photoreal": Character("photoreal"),
    "cartoon": Character(
        "cartoon", skin=(250, 214, 170), lid=(240, 196, 150), iris=(40, 90, 170),
        sclera=(255, 255, 255), line=(20, 20, 30), brow=(60, 40, 20), mouth=(200, 60, 70),
        eye_width=0.16, eye_open=0.14, cartoon=True,
    ),
}
"""Built-in characters; an unknown name is a ``ValueError`` in :func:`character`."""


def character(name: str) -> Character:
    """Return the built-in character ``name``.

    Raises
    ------
    ValueError
        Naming the field ``character`` if the name is unknown.
    """
    if name not in CHARACTERS:
        raise ValueError(f"character: unknown {name!r}; choose one of {sorted(CHARACTERS)}")
    return CHARACTERS[name]


def tinted(base: Character, key: str) -> Character:
    """Return ``base`` with its iris and skin tinted by a hash of ``key``.

    Used by placeholder clips so every stimulus looks different at a glance.
    """
    digest = hashlib.sha256(key.encode()).digest()
    iris = (digest[0] // 2 + 40, digest[1] // 2 + 40, digest[2] // 2 + 40)
    shift = (digest[3] % 40) - 20
    skin = tuple(int(np.clip(c + shift, 0, 255)) for c in base.skin)
    return replace(base, iris=iris, skin=skin)  # type: ignore[arg-type]


def _ramp(distance: np.ndarray, px: float) -> np.ndarray:
    """Coverage in [0, 1] from a signed distance (positive = inside) with a 1-pixel ramp."""
    return np.clip(distance / px + 0.5, 0.0, 1.0)


def _paint(img: np.ndarray, cover: np.ndarray, colour: tuple[int, int, int]) -> None:
    img += cover[..., None] * (np.asarray(colour, dtype=np.float32) - img)


class EyeRegion:
    """A pair of eyes with upper and lower lids, brows and the top of the nose.

    Parameters
    ----------
    char : Character
        Colours and proportions.
    height, width : int
        Frame size in pixels.
    """

    def __init__(self, char: Character, height: int, width: int) -> None:
        self.char, self.h, self.w = char, height, width
        ys, xs = np.mgrid[0:height, 0:width].astype(np.float32)
        self.y, self.x = ys / height, xs / height  # unit = frame height
        self.px = 1.0 / height
        aspect = width / height
        self.centres = (aspect * 0.5 - aspect * 0.22, aspect * 0.5 + aspect * 0.22)
        self.cy = 0.52
        self.a = char.eye_width * aspect
        base = np.full((height, width, 3), char.skin, dtype=np.float32)
        self._base = base

    def draw(self, blink: float, lower_dy: float = 0.0, lower_dx: float = 0.0,
             pitch_deg: float = 0.0) -> np.ndarray:
        """Draw one frame.

        Parameters
        ----------
        blink : float
            Upper-lid blendshape weight, 0 = open, 1 = closed (values above 1 squeeze).
        lower_dy, lower_dx : float
            Lower-lid displacement as a fraction of the eye opening (up is positive) and of the
            eye half-width (towards the nose is positive).
        pitch_deg : float
            Head pitch; shifts the region vertically (a small-angle projection).

        Returns
        -------
        numpy.ndarray
            ``uint8`` RGB image, shape ``(height, width, 3)``.
        """
        c = self.char
        img = self._base.copy()
        shift = np.tan(np.radians(pitch_deg)) * 0.8
        cy = self.cy + shift
        for side, cx in enumerate(self.centres):
            toward_nose = 1.0 if side == 0 else -1.0
            u = (self.x - cx - toward_nose * lower_dx * self.a * 0.15) / self.a
            bell = np.clip(1.0 - u * u, 0.0, None)
            lower = cy + c.eye_open * 0.45 * bell - lower_dy * c.eye_open * 0.25 * bell
            upper_open = cy - c.eye_open * bell
            upper = upper_open + blink * (lower - upper_open)
            inside_x = _ramp((1.0 - np.abs(u)) * self.a, self.px)
            opening = np.minimum(self.y - upper, lower - self.y)
            eye = _ramp(opening, self.px) * inside_x
            _paint(img, eye, c.sclera)
            r = np.hypot(self.x - cx, self.y - (cy - c.eye_open * 0.1))
            _paint(img, _ramp(c.eye_open * 0.75 - r, self.px) * eye, c.iris)
            _paint(img, _ramp(c.eye_open * 0.3 - r, self.px) * eye, (15, 12, 12))
            # The lid skin above the margin follows the margin down, like the lid's blendshape.
            lid = _ramp(np.minimum(upper - self.y, self.y - (upper - c.eye_open * 0.5)), self.px)
            _paint(img, lid * inside_x, c.lid)
            thick = self.px * (3.0 if c.cartoon else 1.6)
            margin = _ramp(thick - np.abs(self.y - upper), self.px) * inside_x
            _paint(img, margin, c.line)
            lower_line = _ramp(thick * 0.5 - np.abs(self.y - lower), self.px) * inside_x
            _paint(img, lower_line * 0.6, c.line)
            by = cy - c.eye_open * 2.3 - 0.04 * (1.0 - ((self.x - cx) / self.a) ** 2)
            _paint(img, _ramp(0.018 - np.abs(self.y - by), self.px) * inside_x, c.brow)
        return np.clip(img + 0.5, 0, 255).astype(np.uint8)
