"""The 3-D characters of the mesh renderer: each one's head geometry and look, one rig for all.

A :class:`Shape3D` holds the numbers :func:`~.mesh.mannequin.build_head` turns into a mesh (mm; x to
the viewer's right, y up with the eye line at 0, z towards the camera); a :class:`Look` the colours
and the shading style. Blink characters (Ch2): ``photoreal`` and ``cartoon``; smile characters (Ch3,
Ch4): ``SD`` (female) and ``KB`` (male), built after their actors' proportions, and ``CP``, the
cartoon-like character of Ch4 Exp2. Every character shares the rig (:mod:`~.rig`): the same eyelid
parametrisation and the same seven smile anchors, so one curve drives each alike.

Notes
-----
The realistic proportions follow adult anthropometric averages (Farkas 1994): pupils about
62 mm apart, palpebral fissure about 28 × 10 mm, eye line to nose tip 45 mm, to the mouth
72 mm, to the chin 115 mm, mouth 48–52 mm wide. The cartoon characters enlarge the eyes and
the cranium, shrink nose and jaw, and are drawn with banded (toon) shading and outlines.

Examples
--------
>>> shape3d("cartoon").eye_radius > shape3d("photoreal").eye_radius
True
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

RGB = tuple[int, int, int]


@dataclass(frozen=True)
class Shape3D:
    """Head geometry of one character (mm). Heights are relative to the eye line (y = 0)."""

    name: str
    crown_y: float = 122.0
    chin_y: float = -115.0
    skull_half_width: float = 75.0
    cheek_half_width: float = 70.0
    jaw_half_width: float = 57.0
    chin_half_width: float = 34.0
    head_back_z: float = -188.0
    face_front_z: float = 0.0
    front_exponent: float = 2.4
    eye_x: float = 31.0
    eye_radius: float = 12.0
    iris_radius: float = 5.9
    pupil_radius: float = 2.0
    fissure_half_width: float = 14.0  # palpebral fissure, medial to lateral canthus
    upper_open_deg: float = 25.0  # upper lid margin above the eye centre at mid-fissure
    lower_open_deg: float = 20.0
    brow_y: float = 17.0
    brow_height: float = 5.0
    brow_ridge: float = 4.5
    nose_tip_y: float = -45.0
    nose_tip_height: float = 22.0
    nose_width: float = 16.0  # alar half-width
    nose_bulb: float = 6.5
    mouth_y: float = -72.0
    mouth_half_width: float = 25.0
    lip_fullness: float = 7.0
    chin_height: float = 8.0
    cheek_height: float = 6.0
    nasolabial: float = 0.7
    ear_size: float = 1.0
    neck_half_width: float = 56.0
    hair: str = "short"  # none | short | long
    hairline_y: float = 64.0
    hair_thickness: float = 9.0
    cartoon: bool = False
    targets: tuple[tuple[str, float], ...] | None = None  # hm08 targets; None: parametric head
    mouth_line: tuple[tuple[float, ...], tuple[float, ...]] | None = None  # hm08: lips' seam
    eye_scale: float = 1.0  # hm08 cartoons: each eye's surroundings scaled about its centre
    cranium: float = 1.0  # hm08 cartoons: the skull above the brows scaled


@dataclass(frozen=True)
class Look:
    """Colours (RGB 0–255) and shading style of one character."""

    skin: RGB = (224, 178, 150)
    lips: RGB = (182, 96, 96)
    blush: RGB = (220, 140, 130)
    iris: RGB = (86, 110, 70)
    sclera: RGB = (226, 220, 210)
    pupil: RGB = (18, 14, 14)
    brow: RGB = (80, 56, 42)
    lash: RGB = (34, 24, 22)
    hair: RGB = (74, 52, 38)
    shirt: RGB = (70, 90, 120)
    mouth: RGB = (96, 34, 40)
    teeth: RGB = (236, 230, 214)
    background: tuple[RGB, RGB] = ((86, 92, 104), (44, 47, 56))  # top, bottom of a gradient
    toon: bool = False
    outline: RGB | None = None
    specular: float = 0.14
    shininess: float = 28.0


@dataclass(frozen=True)
class Character3D:
    """A character: its name, geometry and look."""

    name: str
    shape: Shape3D
    look: Look = field(default_factory=Look)


_REAL = Shape3D("photoreal")
_TOON_SHAPE = Shape3D(
    "cartoon",
    crown_y=135.0,
    chin_y=-100.0,
    skull_half_width=82.0,
    cheek_half_width=74.0,
    jaw_half_width=52.0,
    chin_half_width=34.0,
    front_exponent=2.2,
    eye_x=33.0,
    eye_radius=15.0,
    iris_radius=8.5,
    pupil_radius=3.6,
    fissure_half_width=16.5,
    upper_open_deg=34.0,
    lower_open_deg=26.0,
    brow_y=24.0,
    brow_height=5.5,
    brow_ridge=2.0,
    nose_tip_y=-36.0,
    nose_tip_height=13.0,
    nose_width=10.0,
    nose_bulb=7.5,
    mouth_y=-62.0,
    mouth_half_width=22.0,
    lip_fullness=4.5,
    chin_height=5.0,
    cheek_height=8.0,
    nasolabial=0.0,
    ear_size=0.8,
    neck_half_width=44.0,
    hairline_y=78.0,
    hair_thickness=10.0,
    cartoon=True,
)
_TOON_LOOK = Look(
    skin=(246, 198, 160),
    lips=(214, 96, 104),
    blush=(248, 160, 150),
    iris=(44, 96, 178),
    sclera=(252, 252, 252),
    pupil=(12, 12, 20),
    brow=(70, 44, 22),
    lash=(20, 20, 30),
    hair=(96, 60, 28),
    shirt=(200, 80, 70),
    mouth=(120, 30, 40),
    background=((120, 168, 206), (70, 110, 150)),
    toon=True,
    outline=(26, 20, 28),
    specular=0.0,
)

_MALE = (("caucasian-male-young", 1.0),)
_FEMALE = (("caucasian-female-young", 1.0),)
HM08_SHAPES: dict[str, Shape3D] = {
    "photoreal": replace(
        _REAL,
        targets=(("caucasian-male-young", 0.55), ("caucasian-female-young", 0.45),
                 ("head-oval", 0.3)),
        hairline_y=66.0, hair_thickness=7.0, lip_fullness=9.0, brow_height=7.0,
    ),
    "cartoon": replace(
        _TOON_SHAPE,
        targets=(("caucasian-female-young", 0.5), ("head-round", 0.6),
                 ("nose-scale-horiz-decr", 0.7), ("nose-scale-vert-decr", 0.6),
                 ("nose-scale-depth-decr", 0.6), ("chin-prominent-decr", 0.5),
                 ("neck-scale-horiz-decr", 0.5)),
        eye_scale=1.3, cranium=1.08, iris_radius=7.4, pupil_radius=3.0,
        hairline_y=70.0, hair_thickness=9.0,
    ),
    "SD": replace(
        _REAL,
        name="SD",
        targets=_FEMALE + (("head-oval", 0.5), ("nose-scale-horiz-decr", 0.35),
                           ("nose-point-width-decr", 0.4), ("mouth-upperlip-volume-incr", 0.35),
                           ("mouth-lowerlip-volume-incr", 0.35), ("chin-width-decr", 0.3),
                           ("neck-scale-horiz-decr", 0.4)),
        hair="long", hairline_y=64.0, hair_thickness=8.0, lip_fullness=10.0, brow_height=6.0,
    ),
    "KB": replace(
        _REAL,
        name="KB",
        targets=_MALE + (("head-square", 0.5), ("mouth-scale-horiz-incr", 0.2)),
        hair="short", hairline_y=70.0, hair_thickness=5.0, lip_fullness=8.0, brow_height=7.5,
    ),
    "CP": replace(
        _TOON_SHAPE,
        name="CP",
        targets=(("caucasian-male-young", 0.6), ("caucasian-female-young", 0.4),
                 ("head-round", 0.8), ("nose-scale-horiz-decr", 0.5),
                 ("nose-scale-vert-decr", 0.8), ("nose-scale-depth-decr", 0.7),
                 ("chin-prominent-decr", 0.6), ("head-scale-vert-decr", 0.3)),
        eye_scale=1.25, cranium=1.1, iris_radius=7.0, pupil_radius=2.8,
        hair="short", hairline_y=72.0, hair_thickness=11.0,
    ),
}  # fmt: skip
"""The hm08 heads (:mod:`~.hm08.head`): MakeHuman targets and a few numbers per character."""

CHARACTERS_3D: dict[str, Character3D] = {
    "mannequin": Character3D("mannequin", replace(_REAL, name="mannequin")),
    "photoreal": Character3D("photoreal", HM08_SHAPES["photoreal"]),
    "cartoon": Character3D("cartoon", HM08_SHAPES["cartoon"], _TOON_LOOK),
    "SD": Character3D(
        "SD",
        HM08_SHAPES["SD"],
        Look(
            skin=(232, 190, 166),
            lips=(190, 92, 100),
            blush=(226, 146, 140),
            iris=(92, 70, 48),
            brow=(96, 66, 46),
            hair=(104, 68, 42),
            shirt=(130, 70, 96),
        ),
    ),
    "KB": Character3D(
        "KB",
        HM08_SHAPES["KB"],
        Look(
            skin=(204, 156, 126),
            lips=(164, 92, 86),
            blush=(196, 130, 110),
            iris=(60, 82, 110),
            brow=(56, 42, 32),
            hair=(48, 36, 28),
            shirt=(60, 80, 70),
            specular=0.22,
        ),
    ),
    "CP": Character3D(
        "CP",
        HM08_SHAPES["CP"],
        replace(
            _TOON_LOOK,
            skin=(246, 200, 160),
            iris=(60, 140, 90),
            hair=(40, 36, 40),
            shirt=(90, 130, 200),
        ),
    ),
}
"""Built-in 3-D characters by name (the same names as the schematic characters, and
``mannequin``, the parametric head the hm08 heads replaced)."""


def character3d(name: str) -> Character3D:
    """The 3-D character ``name`` (``ValueError`` naming ``character`` if unknown)."""
    if name not in CHARACTERS_3D:
        raise ValueError(
            f"character: no 3-D character {name!r}; choose one of {sorted(CHARACTERS_3D)}"
        )
    return CHARACTERS_3D[name]


def shape3d(name: str) -> Shape3D:
    """The geometry of the 3-D character ``name``."""
    return character3d(name).shape
