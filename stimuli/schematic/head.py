"""The smile characters' heads in 3-D: each its own geometry, drawn in a 3/4 view in perspective.

A :class:`HeadShape` is a character's face: skull and jaw, eyes, brows, nose, hair, neck, and —
for a character without recorded data — the artist-sculpted neutral and peak blendshapes (CP,
Ch4 §4.3.3, Figure 4.9; sculpted "according to common heuristics: the mouth corners move up,
the eyes squint slightly, the nostrils dilate, the mouth opens", §4.4). The smile vertices
(:data:`~perceptlab.stimuli.schematic.face.SMILE_VERTICES`, mm) are drawn where they are in 3-D, so
motion in depth (the part of a curved vertex path that linearising space removes, Ch3 §3.3.2)
shows in the image.

Notes
-----
Coordinates: mm, x to the viewer's right, y up (eye line at 0), z towards the camera. Head pitch
(backward positive, Ch4 §4.2.2) turns the head about the upper-neck joint and head and neck
about the lower-neck joint at the sternum (Figure 4.4). The camera looks at the head from
:data:`CAMERA_MM` in front, turned by :data:`YAW_DEG` about the vertical axis (a 3/4 view), and
projects in perspective: ``X = x D / (D − z)``. Skull, jaw, hair and shoulders are ellipsoids,
whose perspective images are drawn as ellipses (their orthographic outline, scaled by the
perspective factor at their centre); the skin is shaded by the ellipsoid's normal (light from the
camera's upper left), so the turn of the head reads. The frame holds the whole head at any pitch
of the thesis's range (12° + 3° plus noise): the chin and the crown stay inside.

Examples
--------
>>> import numpy as np
>>> from perceptlab.stimuli.schematic.face import character
>>> face = SmileFace(character("CP"), 120, 160)
>>> neutral, _ = HEADS["CP"].sculpted
>>> face.draw(neutral).shape
(120, 160, 3)
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from perceptlab.stimuli.schematic.face import Character, Grid, draw_brow, draw_eye, paint, ramp

YAW_DEG = 28.0
"""The 3/4 view: the camera is turned this far about the vertical axis (the face's left side,
the viewer's right, turns towards the camera)."""

CAMERA_MM = 900.0
"""Camera distance from the origin (between the eyes), mm."""

UPPER_NECK = np.array([0.0, -72.0, -58.0])
LOWER_NECK = np.array([0.0, -215.0, -45.0])
"""Pivots of the two neck joints (Ch4 §4.2.2: a joint at the base of the neck, the sternum)."""

FRAME_TOP_MM, FRAME_BOTTOM_MM = 140.0, -130.0
"""Vertical extent of the view at the origin's depth: crown to upper chest."""


@dataclass(frozen=True)
class HeadShape:
    """One character's head (mm, see the module notes for axes)."""

    name: str
    skull: tuple[float, float, float] = (72.0, 90.0, 92.0)
    skull_centre: tuple[float, float, float] = (0.0, 10.0, -62.0)
    jaw_width: float = 56.0
    eye_x: float = 31.0
    eye_half_width: float = 14.0
    eye_open: float = 10.0
    eye_z: float = 10.0
    nose_tip: tuple[float, float, float] = (0.0, -30.0, 30.0)
    nostril_half: float = 11.0
    hair: str = "short"
    hair_colour: tuple[int, int, int] = (60, 45, 35)
    shirt: tuple[int, int, int] = (70, 90, 120)
    neck_width: float = 48.0
    rest_pitch_deg: float = 0.0
    sculpted: tuple[np.ndarray, np.ndarray] | None = field(default=None, compare=False)


# CP's blendshapes, sculpted (no recordings exist): neutral and peak of the seven vertices.
_CP_NEUTRAL = np.array(
    [
        (-25.0, -46.0, 2.0),
        (25.0, -46.0, 2.0),
        (0.0, -43.0, 10.0),
        (0.0, -48.5, 9.5),
        (-38.0, -24.0, 6.0),
        (38.0, -24.0, 6.0),
        (0.0, -80.0, 6.0),
    ]
)
_CP_PEAK = _CP_NEUTRAL + np.array(
    [
        (-6.0, 10.0, -2.0),  # mouth corners up and out
        (6.0, 10.0, -2.0),
        (0.0, 2.0, -0.5),
        (0.0, -8.0, -0.5),  # the mouth opens
        (-2.0, 7.0, 3.0),  # cheeks rise (the eyes squint with them)
        (2.0, 7.0, 3.0),
        (0.0, -7.0, 0.0),  # the jaw drops with the open mouth
    ]
)

HEADS: dict[str, HeadShape] = {
    "SD": HeadShape(
        "SD",
        skull=(69.0, 88.0, 90.0),
        jaw_width=50.0,
        eye_x=30.0,
        eye_open=10.5,
        nose_tip=(0.0, -28.0, 27.0),
        nostril_half=10.0,
        hair="long",
        hair_colour=(88, 58, 38),
        shirt=(120, 70, 90),
        neck_width=42.0,
    ),
    "KB": HeadShape(
        "KB",
        skull=(76.0, 94.0, 96.0),
        jaw_width=62.0,
        eye_x=33.0,
        eye_half_width=14.5,
        eye_open=9.0,
        nose_tip=(0.0, -33.0, 32.0),
        nostril_half=12.0,
        hair="short",
        hair_colour=(45, 35, 30),
        shirt=(60, 80, 110),
        neck_width=54.0,
    ),
    "CP": HeadShape(
        "CP",
        skull=(86.0, 92.0, 88.0),
        skull_centre=(0.0, 12.0, -55.0),
        jaw_width=64.0,
        eye_x=33.0,
        eye_half_width=17.0,
        eye_open=15.0,
        nose_tip=(0.0, -26.0, 24.0),
        nostril_half=8.0,
        hair="tuft",
        hair_colour=(210, 120, 40),
        shirt=(90, 150, 90),
        neck_width=44.0,
        rest_pitch_deg=-6.0,  # §4.4: CP's initial pose had "the head and chin slightly pointing
        # downward, unlike the head pose for the photorealistic characters"
        sculpted=(_CP_NEUTRAL, _CP_PEAK),
    ),
}
"""The smile characters' heads: SD and KB (blendshapes from their recordings), CP (sculpted)."""


def head_shape(name: str) -> HeadShape:
    """The head of smile character ``name`` (``ValueError`` naming ``character`` if none)."""
    if name not in HEADS:
        raise ValueError(f"character: {name!r} has no head; smile characters are {sorted(HEADS)}")
    return HEADS[name]


def _rot_x(deg: float) -> np.ndarray:
    """Backward pitch by ``deg``: points in front (z > 0) move up."""
    t = np.radians(deg)
    c, s = np.cos(t), np.sin(t)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, s], [0.0, -s, c]])


def _rot_y(deg: float) -> np.ndarray:
    t = np.radians(deg)
    c, s = np.cos(t), np.sin(t)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


@dataclass
class Pose:
    """Where the head is: rotations of the head (about the upper neck, then the lower neck)."""

    lower_deg: float = 0.0
    upper_deg: float = 0.0

    def head(self, points: np.ndarray) -> np.ndarray:
        """Head points (n × 3) carried by both neck joints."""
        p = (points - UPPER_NECK) @ _rot_x(self.upper_deg).T + UPPER_NECK
        return self.neck(p)

    def neck(self, points: np.ndarray) -> np.ndarray:
        """Neck points (n × 3) carried by the lower neck joint only."""
        return (points - LOWER_NECK) @ _rot_x(self.lower_deg).T + LOWER_NECK


_VIEW = _rot_y(YAW_DEG)


def project(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Camera view of world points (n × 3): image-plane (n × 2, mm at the origin's depth), depth."""
    p = np.asarray(points, dtype=float) @ _VIEW.T
    k = CAMERA_MM / (CAMERA_MM - p[:, 2])
    return p[:, :2] * k[:, None], p[:, 2]


class SmileFace:
    """A character's head drawn from the smile vertices, with blinks and head pitch (3/4 view)."""

    def __init__(self, char: Character, height: int, width: int) -> None:
        self.char, self.shape = char, head_shape(char.name)
        self.h, self.w = height, width
        scale = height / (FRAME_TOP_MM - FRAME_BOTTOM_MM)
        skull_x = float(project(np.array([self.shape.skull_centre]))[0][0, 0])
        # The turned skull's centre on the frame's vertical centre line.
        self.grid = Grid(height, width, scale, width / 2.0 - skull_x * scale, FRAME_TOP_MM * scale)
        base = np.full((height, width, 3), char.background, dtype=np.float32)
        self._shoulders(base)
        self._base = base

    def _ellipsoid(
        self,
        img: np.ndarray,
        centre: np.ndarray | tuple[float, float, float],
        axes: tuple[float, float, float],
        rotation: np.ndarray,
        colour: tuple[int, int, int],
        shade: bool = True,
    ) -> None:
        """Paint an ellipsoid given its world centre, semi-axes and world rotation."""
        c = np.asarray(centre, dtype=float) @ _VIEW.T
        R = _VIEW @ rotation
        cov = R @ np.diag(np.asarray(axes, dtype=float) ** 2) @ R.T
        k = CAMERA_MM / (CAMERA_MM - c[2])
        c2, cov2 = c[:2] * k, cov[:2, :2] * k * k
        ext = np.sqrt(np.diag(cov2))
        sl, X, Y = self.grid.box(c2[0] - ext[0], c2[0] + ext[0], c2[1] - ext[1], c2[1] + ext[1])
        inv = np.linalg.inv(cov2)
        dx, dy = X - c2[0], Y - c2[1]
        q = inv[0, 0] * dx * dx + 2 * inv[0, 1] * dx * dy + inv[1, 1] * dy * dy
        r = float(np.sqrt(np.linalg.eigvalsh(cov2).min()))
        cover = ramp((1.0 - np.sqrt(q)) * r * 0.5, self.grid.px)
        if shade:  # front-surface normal of the outline; light from the camera's upper left
            nz = np.sqrt(np.clip(1.0 - q, 0.0, 1.0))
            light = 0.7 + 0.3 * np.clip(0.75 * nz - 0.3 * dx / ext[0] + 0.25 * dy / ext[1], 0, 1)
            sub, tone = img[sl], np.asarray(colour, dtype=np.float32)
            sub += cover[..., None] * (tone * light[..., None] - sub)
        else:
            paint(img[sl], cover, colour)

    def _shoulders(self, img: np.ndarray) -> None:
        self._ellipsoid(img, (0.0, -285.0, -50.0), (150.0, 80.0, 70.0), np.eye(3), self.shape.shirt)

    def _neck(self, img: np.ndarray, pose: Pose) -> None:
        s = self.shape
        top = pose.head(np.array([[0.0, -70.0, -40.0]]))[0]
        base = np.array([0.0, -205.0, -45.0])
        mid = 0.5 * (top + base)
        length = float(np.linalg.norm(top - base)) / 2 + 10
        tilt = np.degrees(np.arctan2(top[2] - base[2], top[1] - base[1]))
        skin = tuple(int(v * 0.88) for v in self.char.skin)
        self._ellipsoid(
            img, mid, (s.neck_width / 2, length, s.neck_width / 2 * 1.1), _rot_x(-tilt), skin
        )

    def draw(
        self,
        vertices: np.ndarray,
        blink: float = 0.0,
        lower_deg: float = 0.0,
        upper_deg: float = 0.0,
        neutral: np.ndarray | None = None,
        weight: float = 0.0,
    ) -> np.ndarray:
        """One frame (``uint8`` RGB) from the vertices in :data:`~.face.SMILE_VERTICES` order.

        Parameters
        ----------
        vertices : numpy.ndarray
            ``7 × 3`` positions, mm, before head motion.
        blink : float
            Eye closure, 0 open … 1 closed.
        lower_deg, upper_deg : float
            Lower- and upper-neck pitch, degrees backward (the character's rest pitch is added).
        neutral : numpy.ndarray, optional
            The neutral blendshape: how far the cheeks rose from it sets the squint and the
            shading of cheeks and nasolabial folds.
        weight : float
            The smile channel (0 neutral … 1 peak); widens the nostrils (CP's sculpted peak).
        """
        s, c = self.shape, self.char
        v = np.asarray(vertices, dtype=float)
        rise = 0.0 if neutral is None else float(np.mean(v[4:6, 1] - neutral[4:6, 1]))
        pose = Pose(lower_deg + s.rest_pitch_deg, upper_deg)
        img = self._base.copy()
        self._neck(img, pose)
        head_rot = _rot_x(pose.lower_deg) @ _rot_x(pose.upper_deg)
        sk = np.asarray(s.skull_centre)
        if s.hair in ("long", "short"):
            behind = (0.0, sk[1] + 8, sk[2] - 8)
            grow = (8.0, 10.0, 8.0) if s.hair == "short" else (12.0, 12.0, 12.0)
            self._ellipsoid(
                img,
                pose.head(np.array([behind]))[0],
                np.add(s.skull, grow),
                head_rot,
                s.hair_colour,
                shade=False,
            )
            if s.hair == "long":
                self._ellipsoid(
                    img,
                    pose.head(np.array([[0.0, -60.0, -85.0]]))[0],
                    (s.skull[0] + 4, 95.0, 40.0),
                    head_rot,
                    s.hair_colour,
                    shade=False,
                )
        chin_y = float(v[6, 1])
        jaw_top = -15.0
        jaw_c = (0.0, 0.5 * (chin_y + jaw_top) - 3.0, -40.0)
        jaw_ax = (s.jaw_width, 0.5 * (jaw_top - chin_y) + 7.0, 47.0)
        self._ellipsoid(img, pose.head(np.array([jaw_c]))[0], jaw_ax, head_rot, c.skin)
        self._ellipsoid(img, pose.head(sk[None])[0], s.skull, head_rot, c.skin)
        if s.hair == "tuft":
            top = pose.head(np.array([[0.0, sk[1] + s.skull[1] - 6, sk[2] + 10]]))[0]
            self._ellipsoid(img, top, (28.0, 16.0, 22.0), head_rot, s.hair_colour, shade=False)
        self._ear(img, pose, head_rot)
        self._features(img, v, pose, blink, rise, weight)
        return np.clip(img + 0.5, 0, 255).astype(np.uint8)

    def _ear(self, img: np.ndarray, pose: Pose, rot: np.ndarray) -> None:
        s = self.shape
        side = 1.0 if YAW_DEG > 0 else -1.0  # the ear on the side turned away is hidden
        centre = (-side * (s.skull[0] - 4), -12.0, s.skull_centre[2] + 8)
        self._ellipsoid(
            img, pose.head(np.array([centre]))[0], (6.0, 16.0, 10.0), rot, self.char.lid
        )

    def _features(
        self, img: np.ndarray, v: np.ndarray, pose: Pose, blink: float, rise: float, weight: float
    ) -> None:
        s, c, g = self.shape, self.char, self.grid
        ex, ez = s.eye_x, s.eye_z
        hw = s.eye_half_width
        named = {"bridge": (0.0, -4.0, 20.0), "tip": s.nose_tip}
        for side, sign in (("r", -1.0), ("l", 1.0)):
            named[f"eye_{side}"] = (sign * ex, 0.0, ez)
            named[f"eye_{side}_in"] = (sign * (ex - hw), 0.0, ez + 3)  # the inner corner, forward
            named[f"eye_{side}_out"] = (sign * (ex + hw), 0.0, ez - 6)  # the outer, further back
            named[f"eye_{side}_top"] = (sign * ex, s.eye_open, ez)
            named[f"nostril_{side}"] = (
                sign * s.nostril_half,
                s.nose_tip[1] - 2,
                s.nose_tip[2] - 12,
            )
        keys = list(named)
        world = pose.head(np.vstack([np.array([named[k] for k in keys]), v]))
        pts, _ = project(world)
        at = dict(zip(keys, pts[: len(keys)], strict=True))
        mouth = pts[len(keys) :]
        squint = float(np.clip(rise / 6.0, 0.0, 1.0))
        for side, nose in (("r", 1.0), ("l", -1.0)):
            centre = at[f"eye_{side}"]
            a = 0.5 * abs(at[f"eye_{side}_out"][0] - at[f"eye_{side}_in"][0])
            oh = max(float(at[f"eye_{side}_top"][1] - centre[1]), 1e-3) / 1.45
            draw_eye(img, g, c, centre[0], centre[1], a, oh, blink, 0.8 * squint, 0.0, nose)
            draw_brow(img, g, c, centre[0], centre[1], a, oh)
        self._nose(img, at, weight)
        for k, fold_to in ((4, 0), (5, 1)):
            cx, cy = mouth[k]
            sl, X, Y = g.box(cx - 14, cx + 14, cy - 9, cy + 9)
            blob = 1.0 - np.hypot((X - cx) / 13.0, (Y - cy) / 8.0)
            paint(img[sl], np.clip(blob, 0, 1) * min(0.2 + 0.12 * max(rise, 0.0), 0.8), c.cheek)
            nostril = at["nostril_r" if k == 4 else "nostril_l"]
            corner = mouth[fold_to] + np.array([(-3.0 if k == 4 else 3.0), -2.0])
            self._segment(img, nostril, corner, 0.7, 0.08 + 0.25 * min(max(rise, 0) / 6.0, 1.0))
        self._mouth(img, mouth)

    def _segment(
        self, img: np.ndarray, a: np.ndarray, b: np.ndarray, half_width: float, alpha: float
    ) -> None:
        """A soft line from ``a`` to ``b`` (image-plane mm) in the line colour."""
        g = self.grid
        sl, X, Y = g.box(
            min(a[0], b[0]) - 2, max(a[0], b[0]) + 2, min(a[1], b[1]) - 2, max(a[1], b[1]) + 2
        )
        d = np.asarray(b) - np.asarray(a)
        t = np.clip(((X - a[0]) * d[0] + (Y - a[1]) * d[1]) / max(float(d @ d), 1e-9), 0, 1)
        dist = np.hypot(X - a[0] - t * d[0], Y - a[1] - t * d[1])
        paint(img[sl], alpha * ramp(half_width - dist, g.px), self.char.line)

    def _nose(self, img: np.ndarray, at: dict, weight: float) -> None:
        c = self.char
        self._segment(img, at["bridge"], at["tip"], 1.2, 0.35)
        dilate = 1.0 + 0.35 * float(np.clip(weight, 0, 1)) * (self.shape.sculpted is not None)
        for k in ("nostril_r", "nostril_l"):
            x, y = at[k]
            sl, X, Y = self.grid.box(x - 6, x + 6, y - 4, y + 4)
            blob = 1.0 - np.hypot((X - x) / (3.2 * dilate), (Y - y) / 1.8)
            paint(img[sl], 0.65 * ramp(blob * 3.0, self.grid.px), c.line)
        x, y = at["tip"]
        sl, X, Y = self.grid.box(x - 8, x + 8, y - 6, y + 6)
        paint(img[sl], 0.25 * np.clip(1 - np.hypot((X - x) / 7, (Y - y) / 5), 0, 1), c.lid)

    def _mouth(self, img: np.ndarray, m: np.ndarray) -> None:
        (xr, yr), (xl, yl), (xu, yu), (xd, yd) = m[0], m[1], m[2], m[3]
        g = self.grid
        sl, X, Y = g.box(xr - 3, xl + 3, min(yd, yr, yl) - 5, max(yu, yr, yl) + 5)

        def through(xm: float, ym: float) -> np.ndarray:
            # The parabola through both corners and a lip midpoint (Lagrange form in x).
            xm = float(np.clip(xm, xr + 0.2 * (xl - xr), xl - 0.2 * (xl - xr)))
            return (
                yr * (X - xm) * (X - xl) / ((xr - xm) * (xr - xl))
                + ym * (X - xr) * (X - xl) / ((xm - xr) * (xm - xl))
                + yl * (X - xr) * (X - xm) / ((xl - xr) * (xl - xm))
            )

        upper, lower = through(xu, yu), through(xd, yd)
        px = g.px
        inside_x = ramp(np.minimum(X - xr, xl - X), px)
        gap = ramp(np.minimum(upper - Y - 1.5, Y - lower - 1.5), px) * inside_x
        paint(img[sl], gap, (90, 30, 35))
        teeth = ramp(np.minimum(upper - 1.5 - Y, Y - (upper - 4.0)), px) * gap
        paint(img[sl], 0.8 * teeth, (235, 230, 220))
        thick = 2.4 if self.char.cartoon else 1.6
        for line in (upper, lower):
            paint(img[sl], ramp(thick - np.abs(Y - line), px) * inside_x, self.char.mouth)
