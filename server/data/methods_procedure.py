"""The Method section's procedure, design and analysis plan (`methods_text.py` has the
participants and the stimuli)."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from perceptlab.analysis.report.apa import fmt_num
from perceptlab.server.data.methods_format import Block
from perceptlab.server.data.methods_text import count, listed

if TYPE_CHECKING:
    from perceptlab.server.data.methods import Facts
    from perceptlab.server.design.schema import Design


def procedure(facts: Facts) -> list[Block]:
    design = facts.design
    steps = []
    if design.consent:
        steps.append("read the study's information and gave their consent")
    before = [q for q in design.questions if q.when == "before"]
    if before:
        steps.append(f"answered {count(len(before), 'questionnaire item')}")
    steps.append("read the instructions")
    if design.calibration is not None:
        steps.append("calibrated their screen")
    if design.practice.stimuli:
        steps.append(f"took {count(len(design.practice.stimuli), 'practice trial')}")
    text = f"Participants {listed(steps)}, then took the main trials"
    trials = _trials_per_participant(facts)
    text += f" ({trials} per participant)." if trials else "."
    text += " " + trial_structure(design)
    text += " " + order(design)
    if design.playback.self_initiated:
        text += (
            " No breaks were scheduled; as each clip started only when the participant "
            "started it, they could rest between any two trials."
        )
    else:
        text += " No breaks were scheduled."
    after = [q for q in design.questions if q.when == "after"]
    if after:
        text += f" After the last trial they answered {count(len(after), 'questionnaire item')}."
    if facts.median_minutes is not None:
        text += (
            f" The median session lasted {fmt_num(facts.median_minutes, 1)} min "
            f"({count(facts.timed, 'completed session')})."
        )
    out = [Block("p", text)]
    if facts.median_minutes is None:
        out.append(Block("note", "no session of a person has completed: give its duration."))
    return out


def _trials_per_participant(facts: Facts) -> str:
    data = facts.screened.data
    if data.empty:
        return ""
    sizes = sorted(set(data.groupby("participant", observed=True).size()))
    return str(sizes[0]) if len(sizes) == 1 else f"{sizes[0]} to {sizes[-1]}"


def trial_structure(design: Design) -> str:
    playback = design.playback
    start = (
        f"participants started it themselves ({playback.start_key} or a tap)"
        if playback.self_initiated
        else "it played as soon as it was shown"
    )
    plays = (
        f"it could be played up to {count(playback.max_plays, 'time')}"
        if playback.replays
        else "it played once"
    )
    if design.trial == "choice":
        choice = design.choice_options
        shown = (
            f"two clips one after the other, {choice.gap_ms} ms of blank between them"
            if choice.presentation == "sequential"
            else "two clips side by side"
        )
        return (
            f"Each trial showed {shown}; {start}. When both had played, participants chose "
            f"one, answering “{choice.question}” (1 or F for the first, 2 or J for the second, "
            "or a tap on its button)."
        )
    return (
        f"Each trial showed one clip; {start} and {plays}. Once it had played to its end, "
        f"participants answered {scale_text(design)}."
    )


def scale_text(design: Design) -> str:
    """The scale and its anchors: '“How natural…?” on a 7-point scale (1 = …, 7 = …)'."""
    parts = []
    scales: list[Any] = [*design.scales] if design.scales else [design.first_scale]
    for scale in scales:
        if scale.type == "likert":
            anchors = ", ".join(f"{k} = {v}" for k, v in sorted(scale.anchors.items()))
            told = f" ({anchors})" if anchors else ""
            parts.append(f"“{scale.question}” on a {scale.points}-point scale{told}")
        else:
            moved = "; it had to be moved before answering" if scale.require_movement else ""
            parts.append(
                f"“{scale.question}” on a slider from {scale.min} ({scale.labels[0]}) to "
                f"{scale.max} ({scale.labels[1]}) in steps of {scale.step}{moved}"
            )
    return listed(parts)


def order(design: Design) -> str:
    blocks = design.blocks
    shuffled = "in random order" if blocks.shuffle else "in a fixed order"
    if blocks.by is None and blocks.lists is None:
        text = f"The trials ran in one block, {shuffled}"
    else:
        by = f"by {blocks.by}" if blocks.by else "by the design's lists"
        ordering = {"random": "in random order", "fixed": "in a fixed order"}.get(
            blocks.order, "alternating"
        )
        text = f"The trials ran in blocks {by}, the blocks {ordering}, the trials {shuffled}"
    if blocks.repetitions > 1:
        text += f"; each block was shown {count(blocks.repetitions, 'time')}"
    if design.adaptive is not None:
        text = (
            f"The procedures' trials were interleaved "
            f"{'at random' if design.adaptive.interleave == 'random' else 'in turn'}, each "
            "procedure running until its stopping rule"
        )
    return text + "."


def design_paragraph(design: Design, result: dict[str, Any]) -> str:
    def one(factor, said: str = "") -> str:
        return f"{len(factor.levels)} ({factor.name}: {', '.join(factor.levels)}{said})"

    within = [one(f) for f in design.within]
    between = [one(f, "; between participants") for f in design.between]
    shape = (
        "mixed"
        if within and between
        else ("between-participants" if between else "within-participants")
    )
    factors = " × ".join(between + within)
    if design.trial == "choice":
        return (
            f"The study had a {factors} {shape} design; the dependent variable was the "
            "alternative chosen on each trial."
        )
    dv = design.analysis.dv if design.analysis else "response"
    scale = "the rating" if dv == "response" else dv
    text = f"The study had a {factors} {shape} design; the dependent variable was {scale}."
    return text + cells_sentence(result)


def cells_sentence(result: dict[str, Any]) -> str:
    """' Each of the 6 cells held 10 participants' means of 3 trials each.' from the ANOVA's
    own count of trials per cell (`meta.trials_per_cell`); '' where it has none."""
    cells = (result.get("meta") or {}).get("trials_per_cell") or []
    if not cells:
        return ""
    people = sorted({cell["n_participants"] for cell in cells})
    each = sorted(
        {cell["n_trials"] / cell["n_participants"] for cell in cells if cell["n_participants"]}
    )
    held = f"{people[0]}" if len(people) == 1 else f"{people[0]} to {people[-1]}"
    trials = (
        count(int(each[0]), "trial")
        if len(each) == 1 and each[0].is_integer()
        else f"{fmt_num(each[0], 1)} to {fmt_num(each[-1], 1)} trials on average"
    )
    return (
        f" Each of the {len(cells)} cells of the analysis held {held} participants' means, of "
        f"{trials} each."
    )


def analysis_plan(facts: Facts, result: dict[str, Any]) -> list[Block]:
    from perceptlab.server.data.methods_results import plan_text

    prereg = facts.preregistration
    if prereg.get("locked"):
        text = (
            f"The design, the analysis and the exclusion rules were preregistered (lock "
            f"{prereg['sha256'][:12]}, {prereg['locked_at']}, design version {prereg['version']})"
        )
        text += (
            "; the analysis reported here follows it."
            if prereg.get("matches")
            else f"; the analysis reported here departs from it: {listed(prereg['changed'])} "
            "differ."
        )
    else:
        text = "The analysis was not preregistered (the design has no preregistration lock)."
    out = [Block("p", text + " " + exclusion_rules(facts.design))]
    out.append(Block("p", plan_text(facts, result)))
    return out


def exclusion_rules(design: Design) -> str:
    from perceptlab.server.design.schema import Exclusions

    rules = design.analysis.exclusions if design.analysis else Exclusions()
    said = []
    if rules.completed_only:
        said.append("a session not completed")
    if rules.max_failed_catch is not None and design.catch_trials:
        said.append(
            "a failed catch trial"
            if rules.max_failed_catch == 0
            else f"more than {count(rules.max_failed_catch, 'failed catch trial')}"
        )
    if rules.require_played:
        said.append("an answer given before the clip had played to its end")
    if rules.min_median_rt_ms is not None:
        said.append(f"a median response time below {fmt_num(rules.min_median_rt_ms, 0)} ms")
    if rules.zero_variance:
        said.append("the same rating on every trial")
    if rules.same_device:
        said.append("a device that had already taken part")
    if not said:
        return "No participant was to be excluded."
    return (
        f"Participants were to be excluded for {listed(said)}; practice and catch trials were "
        "not analysed."
    )
