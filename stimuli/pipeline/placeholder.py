"""The placeholder model: a schematic eye region that blinks once, tinted by its file's name.

It exists so a design can be previewed before its real clips are decided: every clip is ~1.2 s
(36 frames at 30 fps) with one 9-frame blink (closed at its 4th frame; nine frames is the most
common blink at 30 fps, range 7-13: Trutoiu 2014, Ch2), and its colours come from a hash of the
clip file's stem (``s1.mp4`` → ``"s1"``, given by :func:`~.clip_file.render_clip`), so clips are
told apart at a glance and the bytes follow from the clip's path, not from the stimulus id.

``make`` keys: none besides ``model: placeholder`` (an empty ``make`` means the same).

Examples
--------
>>> clip = render_placeholder("s1", {}, fps=30, width=64, height=48)
>>> clip.frames.shape, round(float(clip.curve["blink"].max()), 3)
((36, 48, 64, 3), 1.0)
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
from perceptlab.stimuli.pipeline.clip import Clip, check_keys, standard_curve
from perceptlab.stimuli.schematic.face import EyeRegion, character, tinted

CLIP_SECONDS = 1.2
BLINK_START_SECONDS = 0.35


def placeholder_blink(fps: int) -> np.ndarray:
    """The placeholder's blink channel: open, then a 9-frame blink at 30 fps, then open.

    A blink of N frames spans N frames from its start to its end inclusive (both open keys, so
    N - 1 frame intervals), as in :mod:`~.blinks`. Here N - 1 = 8 intervals at 30 fps
    (``round(8 * fps / 30)`` at other rates), closed after 3 of them (piecewise linear), starting
    at 0.35 s of a 1.2 s clip.
    """
    n = max(int(round(CLIP_SECONDS * fps)), 4)
    intervals = max(int(round(8 * fps / 30)), 2)
    start = min(int(round(BLINK_START_SECONDS * fps)), n - intervals - 1)
    peak = max(int(round(intervals * 3 / 8)), 1)
    curve = np.zeros(n)
    closing = np.arange(0, peak + 1) / peak
    opening = 1.0 - np.arange(1, intervals - peak + 1) / (intervals - peak)
    curve[start : start + intervals + 1] = np.concatenate([closing, opening])
    return curve


def render_placeholder(
    stimulus: str,
    make: Mapping[str, object],
    *,
    fps: int,
    width: int,
    height: int,
    tint: str | None = None,
) -> Clip:
    """Render a placeholder clip tinted by ``tint`` (default: ``stimulus``).

    Raises
    ------
    ValueError
        Naming the stimulus and key if ``make`` holds anything besides ``model``.
    """
    check_keys(stimulus, make, allowed={"model"})
    blink = placeholder_blink(fps)
    face = EyeRegion(
        tinted(character("photoreal"), stimulus if tint is None else tint), height, width
    )
    cache: dict[float, np.ndarray] = {}
    frames = np.empty((len(blink), height, width, 3), dtype=np.uint8)
    for i, value in enumerate(blink):
        key = round(float(value), 6)
        if key not in cache:
            cache[key] = face.draw(blink=key)
        frames[i] = cache[key]
    return Clip(frames=frames, curve=standard_curve(fps, blink=blink))
