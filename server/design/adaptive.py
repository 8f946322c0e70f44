"""The clips of adaptive procedures: which make parameters a value x gives, and their files.

An alternative's clip is named by its parameters alone (`clip_file`), so the offline build of a
procedure's grid (`perceptlab stimuli build`, the fallback where rendering is off) and a clip
rendered on demand while a session runs are the same file, with the same bytes. Like every
clip it is published under the hash of its content, so the name reveals nothing.
"""

from __future__ import annotations

import hashlib
import json

from perceptlab.server.design.choice import Alternative, Procedure
from perceptlab.server.design.schema import Clips, Design, Stimulus

FOLDER = "adaptive"
KEY_DIGITS = 20


def parameter_value(procedure: Procedure, alternative: Alternative, x: float) -> float | str:
    """The value of the procedure's parameter in `alternative`'s clip when the procedure is at
    `x`: x + offset, or the alternative's fixed value. A whole number is given as an int, so
    9.0 and 9 name one clip."""
    if alternative.value is not None:
        value = alternative.value
    else:
        assert alternative.offset is not None  # an alternative has a value or an offset
        value = round(x + alternative.offset, 9)
    if isinstance(value, float) and value.is_integer():
        return int(value)
    return value


def alternative_make(procedure: Procedure, alternative: Alternative, x: float) -> dict:
    """The full make parameters of `alternative`'s clip at `x`."""
    return {**alternative.make, procedure.parameter: parameter_value(procedure, alternative, x)}


def clip_file(make: dict, clips: Clips) -> str:
    """The clip file of these make parameters (relative to the design's clip folder):
    `adaptive/<key>.mp4`, the key a SHA-256 of the canonical JSON of the parameters and the
    render size and rate."""
    payload = {"make": make, "fps": clips.fps, "width": clips.width, "height": clips.height}
    text = json.dumps(payload, sort_keys=True, separators=(",", ":"))
    return f"{FOLDER}/{hashlib.sha256(text.encode()).hexdigest()[:KEY_DIGITS]}.mp4"


def grid_clips(design: Design) -> list[Stimulus]:
    """Every clip the design's procedures can ask for: each alternative at each grid value.

    These are what `perceptlab stimuli build` renders ahead for a design (the grid fallback)
    and the only adaptive files the server publishes. The ids are the files' keys."""
    if design.adaptive is None:
        return []
    seen: dict[str, Stimulus] = {}
    for procedure in design.adaptive.procedures:
        for x in procedure.grid.values:
            for alternative in procedure.alternatives:
                make = alternative_make(procedure, alternative, x)
                file = clip_file(make, design.clips)
                if file not in seen:
                    key = file.removeprefix(f"{FOLDER}/").removesuffix(".mp4")
                    seen[file] = Stimulus(id=f"adaptive-{key}", file=file, make=make)
    return list(seen.values())
