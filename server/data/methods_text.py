"""The Method section: participants, stimuli (here), procedure, design and the analysis plan
(`methods_procedure.py`), each written from the design (what was run) and the gathered facts
(who took part).

What the platform cannot know (ethics approval, payment, the participants' age) is left to an
editor's note, never made up.
"""

from __future__ import annotations

import math
from collections import Counter
from typing import TYPE_CHECKING, Any

from perceptlab.analysis.report.apa import fmt_num
from perceptlab.server.data.methods_format import Block

if TYPE_CHECKING:
    from perceptlab.server.data.methods import Facts
    from perceptlab.server.design.schema import Design

RECRUITMENT = {
    "link": "through a link to the study's page",
    "prolific": "on Prolific",
    "mturk": "on Amazon Mechanical Turk",
    "custom": "through a participant panel",
}
MODELS = {
    "blink": "animated eye blinks synthesised from the blink model (eyelid motion profiles)",
    "smile": "animated smiles: recorded or modelled smile motion shown on a character's face",
    "external": "video recordings supplied by the experimenters",
}
RENDERERS = {
    "schematic": "schematic renderer (2-D drawings of the face)",
    "mesh": "mesh renderer (a shaded 3-D character)",
}
ADJUSTMENTS = {
    "tukey": "Tukey's method",
    "bonferroni": "Bonferroni's correction",
    "holm": "Holm's correction",
    "sidak": "Šidák's correction",
    "none": "no correction",
}


def count(n: int, word: str, plural: str | None = None) -> str:
    """'1 clip', '3 clips'."""
    return f"{n} {word if n == 1 else plural or word + 's'}"


def listed(items: list[str]) -> str:
    """'a', 'a and b', 'a, b and c'."""
    items = [str(item) for item in items]
    if not items:
        return ""
    return items[0] if len(items) == 1 else ", ".join(items[:-1]) + " and " + items[-1]


def kept_participants(facts: Facts, result: dict[str, Any]) -> list[Any]:
    """The participants the analysis uses: the screened data's, less those the analysis left
    out itself (a within cell missing)."""
    data = facts.screened.data
    if data.empty:
        return []
    left_out = {entry.get("participant") for entry in result.get("excluded", [])}
    return [p for p in data["participant"].unique() if p not in left_out]


def method_section(facts: Facts, result: dict[str, Any]) -> list[Block]:
    from perceptlab.server.data.methods_procedure import (
        analysis_plan,
        design_paragraph,
        procedure,
    )

    out = [Block("h1", "Method"), Block("h2", "Participants"), *participants(facts, result)]
    out += [Block("h2", "Stimuli"), *stimuli(facts)]
    out += [Block("h2", "Procedure"), *procedure(facts)]
    out += [Block("h2", "Design"), Block("p", design_paragraph(facts.design, result))]
    out += [Block("h2", "Analysis plan"), *analysis_plan(facts, result)]
    return out


def _excluded(facts: Facts, result: dict[str, Any]) -> list[dict]:
    if facts.design.trial == "choice":
        return facts.screened.excluded
    return list(result.get("excluded") or [])


def participants(facts: Facts, result: dict[str, Any]) -> list[Block]:
    design = facts.design
    text = (
        f"{count(facts.recruited, 'person', 'people')} started the study, recruited "
        f"{RECRUITMENT[design.recruitment]}; {facts.completed} completed it"
    )
    text += f" and {facts.withdrawn} withdrew." if facts.withdrawn else "."
    excluded = _excluded(facts, result)
    reasons: Counter[str] = Counter()
    for entry in excluded:
        for reason in str(entry.get("reason", "")).split("; "):
            reasons[reason] += 1
    kept = kept_participants(facts, result)
    if excluded:
        why = "; ".join(f"{reason} (n = {n})" for reason, n in reasons.most_common())
        text += (
            f" {count(len(excluded), 'participant')} "
            f"{'was' if len(excluded) == 1 else 'were'} excluded from the analysis (the "
            f"design's exclusion rules and the experimenters' decisions): {why}."
        )
    else:
        text += " No participant was excluded from the analysis."
    text += f" The analysis includes {count(len(kept), 'participant')}"
    cells = _per_cell(facts, kept)
    text += f" ({cells})." if cells else "."
    if facts.pilots:
        text += f" {count(facts.pilots, 'pilot session')} {_are(facts.pilots)} not counted."
    if facts.devices:
        kinds = {"desktop": "a desktop or laptop computer", "touch": "a touch device"}
        used = [
            f"{kinds[kind]} (n = {n})" for kind, n in sorted(facts.devices.items()) if kind in kinds
        ]
        text += f" Completed sessions were run on {listed(used)}." if used else ""
    out = [Block("p", text)]
    if facts.simulated:
        out.append(
            Block(
                "note",
                f"{facts.simulated} of these sessions {_are(facts.simulated)} "
                "simulated participants (perceptlab simulate): these figures describe a "
                "simulation, not people.",
            )
        )
    asked = [question.name for question in design.questions]
    about = (
        f" (the questionnaire's {listed(asked)}: perceptlab participants {design.slug})"
        if asked
        else ""
    )
    out.append(
        Block(
            "note",
            "add the participants' age and gender"
            + about
            + ", their payment, and the ethics approval of the study.",
        )
    )
    return out


def _are(n: int) -> str:
    return "was" if n == 1 else "were"


def _per_cell(facts: Facts, kept: list[Any]) -> str:
    """'SD: n = 60, KB: n = 59, CP: n = 59' over the between cells, '' without any."""
    between = [factor.name for factor in facts.design.between]
    data = facts.screened.data
    if not between or data.empty:
        return ""
    rows = data[data["participant"].isin(kept)].drop_duplicates("participant")
    sizes = rows.groupby(between, observed=True).size()
    order = {f.name: list(f.levels) for f in facts.design.between}
    shown = []
    for key, n in sorted(
        sizes.items(),
        key=lambda item: tuple(
            order[name].index(str(value))
            for name, value in zip(between, _tuple(item[0]), strict=True)
        ),
    ):
        label = ", ".join(str(value) for value in _tuple(key))
        shown.append(f"{label}: n = {n}")
    return ", ".join(shown)


def _tuple(key) -> tuple:
    return key if isinstance(key, tuple) else (key,)


def _makes(design: Design, key: str) -> list[str]:
    """The distinct values of a `make` key over the main clips (or the procedures')."""
    makes = [stimulus.make for stimulus in design.stimuli]
    for procedure in design.adaptive.procedures if design.adaptive else []:
        makes += [alternative.make for alternative in procedure.alternatives]
    values = [str(make[key]) for make in makes if key in make]
    return list(dict.fromkeys(values))


def crossing(design: Design) -> str:
    """'profile (model, linear, ease) × duration (9, 13)'."""
    return " × ".join(f"{factor.name} ({', '.join(factor.levels)})" for factor in design.factors)


def stimuli(facts: Facts) -> list[Block]:
    design = facts.design
    clips = design.clips
    made = [MODELS.get(model, model) for model in _makes(design, "model")]
    what = listed(made) if made else "video clips"
    if design.adaptive is not None:
        text = _adaptive_stimuli(design, what)
    else:
        cells = Counter(
            tuple(stimulus.levels.get(f.name) for f in design.factors)
            for stimulus in design.stimuli
        )
        per = sorted(set(cells.values()))
        each = (
            f"{count(per[0], 'clip')} per combination"
            if len(per) == 1
            else f"{per[0]} to {per[-1]} clips per combination"
        )
        text = (
            f"The stimuli were {count(len(design.stimuli), 'clip')} of {what}, crossing "
            f"{crossing(design)}, {each}."
        )
    renderers = [RENDERERS.get(r, r) for r in _makes(design, "render")] or (
        [RENDERERS["schematic"]] if set(_makes(design, "model")) & {"blink", "smile"} else []
    )
    if renderers:
        text += f" They were rendered with perceptlab's {listed(renderers)}"
        # the render models' default characters (stimuli/pipeline/render.py)
        defaults = {"blink": "photoreal", "smile": "SD"}
        characters = _makes(design, "character") or [
            defaults[m] for m in _makes(design, "model") if m in defaults
        ]
        text += f", showing the character{'s' if len(characters) > 1 else ''} " + (
            f"{listed(characters)}." if characters else "."
        )
    text += f" Each clip was {clips.width} × {clips.height} pixels at {clips.fps} frames per second"
    durations = _durations(facts)
    text += durations + "."
    settings = make_settings(design)
    if settings:
        text += f" Their settings in the design's make columns: {settings}."
    if design.calibration is not None:
        text += (
            f" Clips were shown {fmt_num(design.calibration.clip_width_cm)} cm wide on every "
            "screen, after a calibration in which the participant matched a credit card drawn "
            "on the screen."
        )
    out = [Block("p", text)]
    if not durations and design.adaptive is None:
        out.append(
            Block("note", "give the clips' durations (their files were not found to measure).")
        )
    extra = []
    if design.practice.stimuli:
        extra.append(
            f"{count(len(design.practice.stimuli), 'practice clip')} of the same kind, not "
            "shown in the main trials, opened the session."
        )
    if design.catch_trials:
        extra.append(
            f"{count(len(design.catch_trials), 'catch trial')} asked for an instructed answer."
        )
    if extra:
        out.append(Block("p", " ".join(extra)))
    return out


def _durations(facts: Facts) -> str:
    seconds = facts.clip_seconds
    if seconds:
        low, high = min(seconds), max(seconds)
        if math.isclose(low, high, rel_tol=1e-3):
            return f" and lasted {fmt_num(low)} s"
        return (
            f" and lasted {fmt_num(statistics_mean(seconds))} s on average "
            f"(range {fmt_num(low)}–{fmt_num(high)} s)"
        )
    frames = sorted({float(f) for f in _makes(facts.design, "duration_frames")})
    if frames:
        fps = facts.design.clips.fps
        ms = [1000 * f / fps for f in frames]
        return (
            f"; the blinks lasted {fmt_num(frames[0], 0)}–{fmt_num(frames[-1], 0)} frames "
            f"({fmt_num(ms[0], 0)}–{fmt_num(ms[-1], 0)} ms)"
        )
    return ""


# said in their own sentence (what the clips are, the renderer, the character) or by the design
SAID = {"model", "render", "character", "duration_frames"}


def make_settings(design: Design) -> str:
    """The make keys of the main clips not said otherwise: 'head_motion = with; actor = KB
    or SD; sample = 1 to 3', constant ones first (how the clips were made, to be checked)."""
    factors = {factor.name for factor in design.factors}
    keys = [k for stimulus in design.stimuli for k in stimulus.make if k not in SAID | factors]
    constant, varying = [], []
    for key in dict.fromkeys(keys):
        values = _makes(design, key)
        if len(values) == 1:
            constant.append(f"{key} = {values[0]}")
        elif all(_is_number(v) for v in values):
            numbers = sorted(float(v) for v in values)
            varying.append(f"{key} = {fmt_num(numbers[0], 0)} to {fmt_num(numbers[-1], 0)}")
        else:
            varying.append(f"{key} = {' or '.join(values)}")
    return "; ".join(constant + varying)


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def statistics_mean(values: list[float]) -> float:
    return sum(values) / len(values)


def _adaptive_stimuli(design: Design, what: str) -> str:
    from perceptlab.server.design.choice import Staircase

    assert design.adaptive is not None
    lines = []
    for procedure in design.adaptive.procedures:
        offsets = [
            f"{alt.name} at x {'+' if alt.offset >= 0 else '−'} {fmt_num(abs(alt.offset), 1)}"
            if alt.offset is not None
            else f"{alt.name} at {alt.value}"
            for alt in procedure.alternatives
        ]
        if isinstance(procedure, Staircase):
            steps = ", ".join(fmt_num(step, 1) for step in procedure.steps)
            rule = (
                f"a {procedure.down}-down-{procedure.up}-up staircase from x = "
                f"{fmt_num(procedure.start, 1)} (steps {steps})"
            )
        else:
            rule = "QUEST+ (a uniform prior over its threshold and slope grids)"
        stop = procedure.stop
        until = [f"{stop.reversals} reversals"] if getattr(stop, "reversals", None) else []
        until += [f"posterior SD {fmt_num(stop.sd)}"] if getattr(stop, "sd", None) else []
        until.append(f"{stop.trials} trials")
        rule += f", stopping at {' or '.join(until)}"
        levels = ", ".join(f"{k} = {v}" for k, v in procedure.levels.items())
        lines.append(
            f"{procedure.name} ({levels + '; ' if levels else ''}{rule}; "
            f"{listed(offsets)}; yes: {procedure.yes_when})"
        )
    first = design.adaptive.procedures[0]
    return (
        f"The stimuli were pairs of {what}, made on demand by adaptive procedures that set "
        f"{first.parameter} (x, from {fmt_num(first.grid.start, 1)} to "
        f"{fmt_num(first.grid.to, 1)}): {'; '.join(lines)}."
    )
