"""Clips from the thesis's models: the ``blink`` and ``smile`` models of :func:`build_clips`.

:func:`~.build.build_clips` dispatches on ``make["model"]`` to :data:`MODELS`; each model
returns a :class:`~.clip.Clip` (frames and per-frame curves) that the build encodes as
H.264 MP4 or VP9 WebM with its curve CSV beside it.

``make`` keys of ``model: blink`` (Ch2; :mod:`~.blink_clip`, eye region of
:class:`~perceptlab.stimuli.schematic.face.EyeRegion`)
    ``profile``        model | real | SL | AL | SL-ease | AL-ease (default model)
    ``duration_frames`` blink length N in frames at 30 fps, start and end keys inclusive
                        (7, 9, 11, 13 in Ch2 Exp2), in steps of 0.1 (7.5: the opening
                        phase takes the half frame, :mod:`~.blinks`); default: the
                        exemplar's own
    ``amplitude``      FC (fully closed, default) | NC (naturally closed)
    ``blur``           blur (default) | none — 300 fps render, mean of 10 centred frames, or
                        every 10th frame
    ``character``      photoreal (default) | cartoon
    ``exemplar``       1-based exemplar: the k-th randomly drawn recorded blink, or the model
                        blink selected to match it (:func:`~.blinks.exemplars`; default 1)
    ``lower_lid``      both | vertical | horizontal | none (Ch2 Exp3); default: what the
                        character's rig can do (photoreal both, cartoon vertical, §2.3.3)
    ``seed``           the stored seed of the exemplar selection (default 0)
    ``onset_frame``    frame at which the blink starts (default 8 + (exemplar − 1) mod 5)
    ``clip_frames``    clip length (default: at least 36 frames, 1.2 s at 30 fps)

``make`` keys of ``model: smile`` (Ch3, Ch4; :mod:`~.smile_clip`, head of
:class:`~perceptlab.stimuli.schematic.head.SmileFace`)
    ``smile_type``     spontaneous | posed (recorded smiles) | model | ease (Ch4 model and its
                        ease-in/ease-out counterpart); default spontaneous
    ``space``, ``time`` nonlinear (default) | linear — the SN/SL and TN/TL conditions of Ch3,
                        for recorded smiles only
    ``head_motion``    with (default) | without — plausible head pitch (Ch4 §4.2.2), one track
                        per recorded smile or model sample whatever the condition
    ``character``      SD (default) | KB | CP — the face that shows the smile
    ``actor``          SD | KB — the source of the motion: whose recording (default: the
                        character if SD/KB, else SD) or whose model (default SD, Ch4 §4.2)
    ``sample``         1-based recorded smile within actor × type, or model sample (default 1)
    ``blinks``         guideline (default) | none — blinks placed by Ch6's guideline
    ``seed``           integer base seed (default 0)
    ``lead_ms``, ``tail_ms`` neutral time before and after the smile (default 500 each)

``make`` key of both models
    ``render``         schematic (default) | mesh — the drawings of :mod:`~.face` and
                        :mod:`~.head`, or the shaded 3-D character of :mod:`~.mesh_render`

Boolean-like keys accept yes/no, true/false, 1/0, with/without, blur/none.

Examples
--------
>>> clip = MODELS["blink"]("b1", {"model": "blink", "profile": "SL", "duration_frames": 9},
...                        fps=30, width=64, height=48)
>>> int((clip.curve["blink"] > 0).sum())
7
"""

from __future__ import annotations

from collections.abc import Callable

from perceptlab.stimuli.pipeline.blink_clip import BLINK_KEYS, render_blink
from perceptlab.stimuli.pipeline.clip import Clip
from perceptlab.stimuli.pipeline.smile_clip import SMILE_KEYS, render_smile

MODELS: dict[str, Callable[..., Clip]] = {"blink": render_blink, "smile": render_smile}
"""Model name (``make["model"]``) → renderer."""

KEYS: dict[str, set[str]] = {"blink": BLINK_KEYS, "smile": SMILE_KEYS}
"""Model name → its allowed ``make`` keys (checked before anything is rendered)."""

__all__ = ["KEYS", "MODELS", "render_blink", "render_smile"]
