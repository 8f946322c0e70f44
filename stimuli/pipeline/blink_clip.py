"""The ``blink`` model of the build: one blink in the eye region (Ch2), keys in :mod:`~.render`.

Blink clips are drawn at ``10 × fps`` and brought down with :func:`~.blinks.downsample` applied
to the images (Ch2 §2.3.1); equal channel values reuse the same drawn frame, so only the frames
during the blink cost anything. The curve CSV's ``blink`` column is the point sample of the
animation curve at each frame; with blur, ``blink_shutter`` is the mean over the shutter.

Examples
--------
>>> clip = render_blink("b1", {"model": "blink", "character": "cartoon"}, fps=30, width=64,
...                     height=48)
>>> float(abs(clip.curve["lower_lid_dx"]).max())  # the cartoon's lower lid never moves sideways
0.0
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
from perceptlab.stimuli.mesh.views import RENDERERS, mesh_eyes
from perceptlab.stimuli.models.blinks import blink_curve, downsample, lower_lid
from perceptlab.stimuli.models.recordings import blink_data
from perceptlab.stimuli.pipeline.clip import Clip, check_keys, standard_curve
from perceptlab.stimuli.pipeline.make_keys import choice, flag, integer, named, tenths
from perceptlab.stimuli.schematic.face import EyeRegion, character

BLINK_KEYS = {
    "model",
    "profile",
    "duration_frames",
    "amplitude",
    "blur",
    "character",
    "exemplar",
    "lower_lid",
    "seed",
    "onset_frame",
    "clip_frames",
    "render",
}
ONSETS = 5  # distinct default onset frames, 8 to 12 (see render_blink)
FACTOR = 10  # render-rate multiple for motion blur: 300 fps for 30 fps clips
LOWER_LID = ("both", "vertical", "horizontal", "none")


def render_blink(
    stimulus: str, make: Mapping[str, object], *, fps: int, width: int, height: int
) -> Clip:
    """Render one blink clip (keys in :mod:`~.render`)."""
    check_keys(stimulus, make, BLINK_KEYS)
    exemplar = integer(stimulus, "exemplar", make.get("exemplar", 1), lo=1)
    duration = make.get("duration_frames")
    duration = None if duration in (None, "") else tenths(stimulus, "duration_frames", duration, 3)
    amplitude = choice(stimulus, "amplitude", make.get("amplitude", "FC"), {"fc": "FC", "nc": "NC"})
    blur = flag(stimulus, "blur", make.get("blur", "blur"))
    try:
        char = character(str(make.get("character", "photoreal")))
    except ValueError as exc:
        raise ValueError(named(stimulus, "character", exc)) from exc
    natural = "both" if char.lower_lid_horizontal else "vertical"
    motion = choice(
        stimulus, "lower_lid", make.get("lower_lid", natural), {k: k for k in LOWER_LID}
    )
    if motion in ("both", "horizontal") and not char.lower_lid_horizontal:
        raise ValueError(
            f"stimulus {stimulus!r}: make key 'lower_lid': the {char.name} character cannot move "
            f"its lower lid horizontally (thesis Ch2 §2.3.3); use vertical or none"
        )
    try:
        model, real = blink_data()
        hi = blink_curve(
            str(make.get("profile", "model")),
            duration_frames=duration,
            amplitude=amplitude,  # type: ignore[arg-type]
            exemplar=exemplar,
            seed=integer(stimulus, "seed", make.get("seed", 0)),
            model=model,
            real=list(real),
            factor=FACTOR,
        )
    except ValueError as exc:
        key = str(exc).split(":")[0]
        raise ValueError(named(stimulus, key if key in BLINK_KEYS else "profile", exc)) from exc
    # A linear or ease profile is the same curve for every exemplar of a duration: only the
    # onset tells its exemplars apart, so five onsets make the five exemplars per duration of
    # Ch2 Exp2 five clips ("100 unique blink animations"), not four and a repeat.
    onset = integer(stimulus, "onset_frame", make.get("onset_frame", 8 + (exemplar - 1) % ONSETS))
    blink_frames = (len(hi) - 1) // FACTOR + 1
    n = max(36, onset + blink_frames + 8)
    if "clip_frames" in make:
        n = integer(stimulus, "clip_frames", make["clip_frames"], lo=onset + blink_frames + 1)
    timeline = np.zeros((n - 1) * FACTOR + 1)
    timeline[onset * FACTOR : onset * FACTOR + len(hi)] = hi
    dy, dx = lower_lid(timeline, motion)
    render = choice(stimulus, "render", make.get("render", "schematic"), RENDERERS)
    face = (
        EyeRegion(char, height, width)
        if render == "schematic"
        else mesh_eyes(char.name, height, width)
    )
    frames = _blink_frames(face, timeline, dy, dx, blur)
    channels = {
        "blink": downsample(timeline, FACTOR, blur=False),
        "lower_lid_dy": downsample(dy, FACTOR, blur=False),
        "lower_lid_dx": downsample(dx, FACTOR, blur=False),
    }
    if blur:
        channels["blink_shutter"] = downsample(timeline, FACTOR, blur=True)
    return Clip(frames=frames, curve=standard_curve(fps, **channels))


def _blink_frames(
    face: EyeRegion, w: np.ndarray, dy: np.ndarray, dx: np.ndarray, blur: bool
) -> np.ndarray:
    """Frames at the clip rate: sub-frames drawn once per distinct value, averaged if blurred.

    Only the rows the eyes occupy change, so only those are drawn and averaged.
    """
    cache: dict[tuple[float, float, float], np.ndarray] = {}

    def strip(i: int) -> np.ndarray:
        key = (round(float(w[i]), 5), round(float(dy[i]), 5), round(float(dx[i]), 5))
        if key not in cache:
            cache[key] = face.draw_strip(*key)
        return cache[key]

    n_out = (len(w) - 1) // FACTOR + 1
    frames = np.repeat(face.base_u8[None], n_out, axis=0)
    offsets = np.arange(FACTOR) - FACTOR // 2
    for k in range(n_out):
        idx = [k * FACTOR] if not blur else np.clip(k * FACTOR + offsets, 0, len(w) - 1)
        distinct = {int(i) for i in idx} if blur else {int(idx[0])}
        values = {(w[i], dy[i], dx[i]) for i in distinct}
        mean = (
            strip(int(idx[0]))
            if len(values) == 1
            else np.mean([strip(int(i)) for i in idx], axis=0)
        )
        frames[k, face.rows] = np.clip(mean + 0.5, 0, 255).astype(np.uint8)
    return frames
