"""The scheduler: a pure function from (design, seed, between levels) to the ordered trials.

It touches no database and no clock, so the same seed always gives the same order: the seed is
stored per participant and a resumed session is scheduled again identically. A choice design's
trials are its pairs (`pairs.py`), each shown in both orders when counterbalanced.
"""

from __future__ import annotations

import itertools
import random
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from typing import Protocol

from perceptlab.server.design.pairs import ORDERS, Pair, Shown, design_pairs, practice_pairs
from perceptlab.server.design.schema import Design, Stimulus


@dataclass(frozen=True)
class PlannedTrial:
    """One presentation of one stimulus, or of a pair (a choice trial). Block 0 holds the
    practice trials.

    A choice trial's `stimulus` is its pair's id, its `levels` those both clips share, its
    `alternatives` the two clips in design order (a, b) and `order` which was shown first.
    """

    index: int
    block: int
    stimulus: str
    levels: dict[str, str]
    practice: bool
    catch: bool = False
    alternatives: tuple[dict, dict] | None = None
    order: str | None = None

    def to_dict(self) -> dict:
        """The trial as JSON (`perceptlab schedule`): a rating trial without the choice keys."""
        out = asdict(self)
        if self.alternatives is None:
            del out["alternatives"], out["order"]
        return out


class AnyTrial(Protocol):
    """A planned trial or a stored one (`store.models.Trial`)."""

    stimulus: str
    alternatives: Sequence[dict] | None
    order: str | None


def shown_alternatives(trial: AnyTrial) -> list[dict]:
    """A choice trial's two alternatives in the order shown: "ba" puts b first."""
    assert trial.alternatives is not None  # a choice trial's two clips
    a, b = trial.alternatives
    return [b, a] if trial.order == "ba" else [a, b]


def chosen_and_unchosen(trial: AnyTrial, value: float) -> tuple[dict, dict]:
    """The alternative a choice trial's answer `value` chose (1: the one shown first, 2: the
    second) and the other one."""
    first, second = shown_alternatives(trial)
    return (first, second) if value == 1 else (second, first)


def clip_files(trial: AnyTrial, files: dict[str, str]) -> list[str]:
    """The clip files a trial plays, in the order shown: a choice trial's two alternatives,
    else its stimulus's file (`files` maps stimulus ids to files)."""
    if trial.alternatives is None:
        return [files[trial.stimulus]]
    return [alternative["file"] for alternative in shown_alternatives(trial)]


def between_cells(design: Design) -> list[dict[str, str]]:
    """Every combination of between-participant levels, in declared order ([{}] if none)."""
    names = [factor.name for factor in design.between]
    combinations = itertools.product(*(factor.levels for factor in design.between))
    return [dict(zip(names, combination, strict=True)) for combination in combinations]


def schedule(
    design: Design, seed: int, between: dict[str, str] | None = None
) -> list[PlannedTrial]:
    """The ordered trials of one participant.

    Parameters
    ----------
    design : the experiment design (with its stimuli loaded).
    seed : the participant's seed; the only source of randomness.
    between : the participant's level of each between factor; required when the design has any.
    """
    between = _checked_between(design, between or {})
    rng = random.Random(seed)
    if design.trial == "choice":
        return _choice_schedule(design, rng, between)
    # A practice clip with a level of a between factor is for that group only (e.g. each group
    # practises on its own character); one without is for everyone.
    practice = [
        s
        for s in design.practice.stimuli
        if all(s.levels.get(k, v) == v for k, v in between.items())
    ]
    if design.practice.shuffle:
        rng.shuffle(practice)
    mine = [s for s in design.stimuli if all(s.levels.get(k) == v for k, v in between.items())]
    main: list[tuple[int, Stimulus, bool]] = []
    for number, group in enumerate(_block_sequence(design, mine, rng), start=1):
        order = list(group)
        if design.blocks.shuffle:
            rng.shuffle(order)
        main += [(number, stimulus, False) for stimulus in order]
    for catch in design.catch_trials:  # each at a random place among the main trials
        place = rng.randrange(len(main) + 1)
        block = main[max(place - 1, 0)][0] if main else 1
        main.insert(place, (block, catch, True))
    trials = [_trial(i, 0, stimulus, practice=True) for i, stimulus in enumerate(practice)]
    offset = len(trials)
    trials += [
        _trial(offset + i, block, stimulus, practice=False, catch=catch)
        for i, (block, stimulus, catch) in enumerate(main)
    ]
    return trials


def _choice_schedule(
    design: Design, rng: random.Random, between: dict[str, str]
) -> list[PlannedTrial]:
    """Practice pairs, then the blocks of the design's pairs, each shown in both orders
    (`counterbalance`) or in one order drawn from the seed, `repetitions` times each. Catch
    trials are not part of choice designs (the design checks refuse them)."""
    if design.blocks.lists is not None:
        raise ValueError("blocks.lists does not apply to pairs: group them with blocks.by")
    practice = [p for p in practice_pairs(design) if _for_group(p, between, missing_ok=True)]
    if design.practice.shuffle:
        rng.shuffle(practice)
    trials = [
        _choice_trial(i, 0, shown, practice=True)
        for i, shown in enumerate(_drawn_orders(practice, rng))
    ]
    mine = [pair for pair in design_pairs(design) if _for_group(pair, between)]
    options = design.pairs
    if options is None:  # adaptive procedures only: their trials are created as the session goes
        return trials
    if options.counterbalance:
        shown = [Shown(pair, order) for pair in mine for order in ORDERS]
    else:
        shown = _drawn_orders(mine, rng)
    shown = [item for item in shown for _ in range(options.repetitions)]
    for number, group in enumerate(_block_sequence(design, shown, rng), start=1):
        order = list(group)
        if design.blocks.shuffle:
            rng.shuffle(order)
        offset = len(trials)
        trials += [
            _choice_trial(offset + i, number, item, practice=False) for i, item in enumerate(order)
        ]
    return trials


def _drawn_orders(pairs: list[Pair], rng: random.Random) -> list[Shown]:
    """Each pair in one order drawn from the seed, half of them "ab" and half "ba" (the odd
    one out in either), so that the clip shown first is not mostly the design's `a`."""
    orders = [*ORDERS] * (len(pairs) // 2) + [rng.choice(ORDERS)] * (len(pairs) % 2)
    rng.shuffle(orders)
    return [Shown(pair, order) for pair, order in zip(pairs, orders, strict=True)]


def _for_group(pair: Pair, between: dict[str, str], *, missing_ok: bool = False) -> bool:
    """Whether both stimuli of the pair are for this between group (a practice clip without a
    level of a between factor is for everyone)."""
    return all(
        s.levels.get(k, v if missing_ok else None) == v
        for s in pair.stimuli
        for k, v in between.items()
    )


def _choice_trial(index: int, block: int, shown: Shown, *, practice: bool) -> PlannedTrial:
    pair = shown.pair
    return PlannedTrial(
        index,
        block,
        pair.id,
        pair.levels,
        practice,
        alternatives=pair.alternatives(),
        order=shown.order,
    )


def _trial(
    index: int, block: int, stimulus: Stimulus, *, practice: bool, catch: bool = False
) -> PlannedTrial:
    return PlannedTrial(index, block, stimulus.id, dict(stimulus.levels), practice, catch)


def _checked_between(design: Design, between: dict[str, str]) -> dict[str, str]:
    for factor in design.between:
        if between.get(factor.name) not in factor.levels:
            raise ValueError(
                f"between: participant needs a level of '{factor.name}' "
                f"({', '.join(factor.levels)})"
            )
    extra = set(between) - {factor.name for factor in design.between}
    if extra:
        raise ValueError(f"between: '{sorted(extra)[0]}' is not a between factor")
    return between


def _groups(design: Design, stimuli: list) -> list[list]:
    """The blocks' members (stimuli, or shown pairs: anything with `id` and `levels`)."""
    blocks = design.blocks
    if blocks.by is not None:
        factor = design.factor(blocks.by)
        levels = factor.levels if factor else []
        groups = [[s for s in stimuli if s.levels.get(blocks.by) == level] for level in levels]
        return [group for group in groups if group]
    if blocks.lists is not None:
        by_id = {stimulus.id: stimulus for stimulus in stimuli}
        groups = [[by_id[i] for i in members if i in by_id] for members in blocks.lists.values()]
        return [group for group in groups if group]
    return [stimuli]


def _block_sequence(
    design: Design, stimuli: list[Stimulus] | list[Shown], rng: random.Random
) -> list[list]:
    """The blocks in presentation order, each repetition of the sequence included."""
    groups = _groups(design, stimuli)
    order = design.blocks.order
    repetitions = design.blocks.repetitions
    if order == "random":
        sequence = [group for _ in range(repetitions) for group in groups]
        rng.shuffle(sequence)
        return sequence
    if order == "alternate":
        # A random first block, then the declared cycle: A B A B ... or B A B A ...
        first = rng.randrange(len(groups)) if groups else 0
        groups = groups[first:] + groups[:first]
    return [group for _ in range(repetitions) for group in groups]
