"""The ``smile`` model of the build: a smile on a character's head (Ch3, Ch4), keys in
:mod:`~.render`.

The motion and the face are separate. The motion comes from ``actor``: a recorded smile (its
vertices through :func:`~.smiles.condition`) or a sample of the actor's PCA model of
interpolation functions (its ease counterpart for ``ease``). The face is ``character``'s head
(:mod:`~.head`) with its own blendshapes: model and ease smiles blend the character's neutral and
peak — for SD and KB taken from their own recordings (neutral: the first frame of their first
spontaneous smile; peak: the frame of largest displacement from it over all their spontaneous
smiles, Ch4 §4.3.2), for CP the artist-sculpted pair (§4.3.3, Figure 4.9). A recorded smile shown
on another character moves that character's neutral by the recording's displacements.

Head motion (Ch4 §4.2.2) never varies with the manipulated factor: a recorded smile's track is
made from its recorded, SN-TN interpolation function and shared, noise included, by its four
space × time conditions (the thesis kept "the originally recorded head and torso motion", Ch3
§3.3; the synthetic recordings carry none, so it is generated); a model sample's track is made
from the model profile and shared by the model clip and its ease twin ("the head motion for the
model and ease-in/ease-out condition were identical and proportional to the model smile
profile", §4.3.2). The noise is seeded by the recording or model sample, never by the clip.

Recorded vertices (120 fps) are resampled linearly to the clip's fps. The ``smile`` channel is the
least-squares weight of the shown vertices on the neutral and peak blendshapes.

Examples
--------
>>> a = render_smile("a", {"model": "smile", "smile_type": "model", "sample": 2},
...                  fps=10, width=64, height=48)
>>> b = render_smile("b", {"model": "smile", "smile_type": "ease", "sample": 2},
...                  fps=10, width=64, height=48)
>>> bool((a.curve["head_pitch_deg"] == b.curve["head_pitch_deg"]).all())
True
"""

from __future__ import annotations

import hashlib
from collections.abc import Mapping
from functools import lru_cache

import numpy as np
from perceptlab.stimuli.mesh.views import RENDERERS, mesh_face
from perceptlab.stimuli.models.blinks import blink_curve
from perceptlab.stimuli.models.pca_profile import PCAProfileModel
from perceptlab.stimuli.models.placement import place_blinks
from perceptlab.stimuli.models.recordings import SmileRecording, blink_data, smile_data
from perceptlab.stimuli.models.smiles import (
    blend_weight,
    condition,
    fit_smile_model,
    head_motion,
    peak_frame,
    smile_weight,
    weight_onto,
)
from perceptlab.stimuli.pipeline.clip import Clip, check_keys, standard_curve
from perceptlab.stimuli.pipeline.make_keys import choice, flag, integer, named
from perceptlab.stimuli.schematic.face import character
from perceptlab.stimuli.schematic.head import SmileFace, head_shape

SMILE_KEYS = {
    "model",
    "smile_type",
    "space",
    "time",
    "head_motion",
    "character",
    "actor",
    "sample",
    "blinks",
    "seed",
    "lead_ms",
    "tail_ms",
    "render",
}
RECORDED = ("spontaneous", "posed")


def _recorded(stimulus: str, actor: str, kind: str, sample: int) -> SmileRecording:
    pool = [s for s in smile_data() if s.actor == actor and s.smile_type == kind]
    if not pool:
        raise ValueError(f"stimulus {stimulus!r}: make key 'actor': no {kind} smiles of {actor!r}")
    if sample > len(pool):
        raise ValueError(
            f"stimulus {stimulus!r}: make key 'sample': {actor} has {len(pool)} "
            f"{kind} smiles, got {sample}"
        )
    return pool[sample - 1]


def _spontaneous(actor: str) -> list[SmileRecording]:
    spont = [s for s in smile_data() if s.actor == actor and s.smile_type == "spontaneous"]
    if len(spont) < 2:
        raise ValueError(f"{actor!r} needs >= 2 spontaneous smiles (has {len(spont)})")
    return spont


@lru_cache(maxsize=8)
def data_blendshapes(actor: str) -> tuple[np.ndarray, np.ndarray]:
    """Neutral and peak blendshapes from ``actor``'s spontaneous smiles (Ch4 §4.3.2)."""
    spont = _spontaneous(actor)
    neutral = spont[0].vertices[0]
    frames = np.concatenate([s.vertices for s in spont])
    peak = frames[int(np.argmax(np.linalg.norm(frames - neutral, axis=2).sum(axis=1)))]
    return neutral, peak


@lru_cache(maxsize=8)
def smile_model(actor: str) -> PCAProfileModel:
    """The PCA model of ``actor``'s spontaneous interpolation functions (Ch4 §4.2.1)."""
    spont = _spontaneous(actor)
    return fit_smile_model([blend_weight(s.vertices) for s in spont], spont[0].fps)


def character_blendshapes(name: str) -> tuple[np.ndarray, np.ndarray]:
    """The face's own neutral and peak: sculpted (CP) or from its actor's recordings."""
    sculpted = head_shape(name).sculpted
    return sculpted if sculpted is not None else data_blendshapes(name)


def _resample(values: np.ndarray, src_fps: float, fps: int) -> np.ndarray:
    n_out = int(round((len(values) - 1) * fps / src_fps)) + 1
    t_src = np.arange(len(values)) / src_fps
    t_out = np.arange(n_out) / fps
    flat = values.reshape(len(values), -1)
    out = np.stack([np.interp(t_out, t_src, flat[:, j]) for j in range(flat.shape[1])], axis=1)
    return out.reshape((n_out, *values.shape[1:]))


def _motion(
    stimulus: str, make: Mapping[str, object], fps: int, kind: str, face: str, seed: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, str]:
    """(shown vertices, neutral, peak, head-track profile, head-track key), all at ``fps``."""
    sample = integer(stimulus, "sample", make.get("sample", 1), lo=1)
    lin = {"nonlinear": "N", "n": "N", "linear": "L", "l": "L"}
    space = choice(stimulus, "space", make.get("space", "nonlinear"), lin)
    time = choice(stimulus, "time", make.get("time", "nonlinear"), lin)
    if kind in RECORDED:
        actor = str(make.get("actor", face if face in ("SD", "KB") else "SD"))
        rec = _recorded(stimulus, actor, kind, sample)
        shown = condition(rec.vertices, f"S{space}-T{time}")
        v1, vp = rec.vertices[0], rec.vertices[peak_frame(rec.vertices)]
        if face != actor:  # retarget: the recording's displacements on the face's own neutral
            try:
                neutral, _ = character_blendshapes(face)
            except ValueError as exc:
                raise ValueError(named(stimulus, "character", exc)) from exc
            shown, vp, v1 = shown - v1 + neutral, vp - v1 + neutral, neutral
        track = _resample(blend_weight(rec.vertices), rec.fps, fps)  # the SN-TN curve
        return _resample(shown, rec.fps, fps), v1, vp, track, f"recording {actor} {rec.smile}"
    if (space, time) != ("N", "N"):
        raise ValueError(
            f"stimulus {stimulus!r}: make key 'space'/'time' apply to recorded "
            f"smiles only, not smile_type {kind!r}"
        )
    actor = str(make.get("actor", "SD"))
    try:
        model = smile_model(actor)
    except ValueError as exc:
        raise ValueError(named(stimulus, "actor", exc)) from exc
    try:
        neutral, peak = character_blendshapes(face)
    except ValueError as exc:
        raise ValueError(named(stimulus, "character", exc)) from exc
    w, _ = smile_weight(model, kind, sample, fps, seed)  # type: ignore[arg-type]
    track, _ = smile_weight(model, "model", sample, fps, seed)
    shown = neutral + w[:, None, None] * (peak - neutral)
    return shown, neutral, peak, track, f"model {actor} {sample}"


def render_smile(
    stimulus: str, make: Mapping[str, object], *, fps: int, width: int, height: int
) -> Clip:
    """Render one smile clip (keys in :mod:`~.render`)."""
    check_keys(stimulus, make, SMILE_KEYS)
    kind = choice(
        stimulus,
        "smile_type",
        make.get("smile_type", "spontaneous"),
        {k: k for k in (*RECORDED, "model", "ease")},
    )
    try:
        char = character(str(make.get("character", "SD")))
        head_shape(char.name)
    except ValueError as exc:
        raise ValueError(named(stimulus, "character", exc)) from exc
    seed = integer(stimulus, "seed", make.get("seed", 0))
    smile_v, v1, vp, track, track_key = _motion(stimulus, make, fps, kind, char.name, seed)
    lead = int(round(integer(stimulus, "lead_ms", make.get("lead_ms", 500)) * fps / 1000))
    tail = int(round(integer(stimulus, "tail_ms", make.get("tail_ms", 500)) * fps / 1000))
    v = np.concatenate([np.repeat(smile_v[:1], lead, 0), smile_v, np.repeat(smile_v[-1:], tail, 0)])
    n = len(v)
    weight = weight_onto(v, v1, vp)
    lower = upper = np.zeros(n)
    if flag(stimulus, "head_motion", make.get("head_motion", "with")):
        profile = np.concatenate([np.zeros(lead), track, np.zeros(tail)])
        key = int.from_bytes(hashlib.sha256(track_key.encode()).digest()[:4], "little")
        lower, upper = head_motion(np.clip(profile, 0, None), np.random.default_rng([seed, 7, key]))
    blink = np.zeros(n)
    if flag(stimulus, "blinks", make.get("blinks", "guideline")):
        blink = _guideline_blinks(lead, lead + len(smile_v) - 1, fps, n)
    render = choice(stimulus, "render", make.get("render", "schematic"), RENDERERS)
    face = (
        SmileFace(char, height, width)
        if render == "schematic"
        else mesh_face(char.name, height, width)
    )
    frames = np.stack(
        [
            face.draw(v[i], blink[i], lower[i], upper[i], neutral=v1, weight=weight[i])
            for i in range(n)
        ]
    )
    curve = standard_curve(
        fps,
        blink=blink,
        smile=weight,
        head_pitch_deg=lower + upper,
        neck_lower_deg=lower,
        neck_upper_deg=upper,
    )
    return Clip(frames=frames, curve=curve)


def _guideline_blinks(onset: int, offset: int, fps: int, n: int) -> np.ndarray:
    """A 9-frame model blink closed at each frame :func:`place_blinks` gives."""
    model, real = blink_data()
    hi = blink_curve("model", duration_frames=9, model=model, real=list(real), factor=10)
    apex = int(np.argmax(hi))
    t_hi = (np.arange(len(hi)) - apex) / 300.0
    out = np.zeros(n)
    for closed in place_blinks(onset, offset, fps, n):
        t = (np.arange(n) - closed) / fps
        out = np.maximum(out, np.interp(t, t_hi, hi, left=0.0, right=0.0))
    return out
