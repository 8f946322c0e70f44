"""The pairs of a choice design: which two stimuli each fixed choice trial (2AFC) shows.

`pairs.compare: FACTOR` pairs stimuli that have the same levels of every other factor: within
each such cell, the k-th stimulus of one level of FACTOR (in the design's order) with the k-th
of the other, for every two levels (in the factor's order, so the earlier level is `a`).
`pairs.list` names the pairs (`a`, `b`) outright. Practice pairs come from `practice.pairs`.
"""

from __future__ import annotations

import hashlib
import itertools
from dataclasses import dataclass

from perceptlab.server.design.schema import Design, Stimulus

ID_MAX = 64  # the trials' `stimulus` column
ORDERS = ("ab", "ba")


@dataclass(frozen=True)
class Pair:
    """Two stimuli shown in one choice trial; `a` and `b` in design order."""

    a: Stimulus
    b: Stimulus

    @property
    def id(self) -> str:
        """`a~b` (ids never contain `~`), or a short hash of it when that is too long."""
        text = f"{self.a.id}~{self.b.id}"
        if len(text) <= ID_MAX:
            return text
        return "pair-" + hashlib.sha256(text.encode()).hexdigest()[:20]

    @property
    def levels(self) -> dict[str, str]:
        """The levels both stimuli share (for `compare`, all but the compared factor's)."""
        return {k: v for k, v in self.a.levels.items() if self.b.levels.get(k) == v}

    @property
    def stimuli(self) -> tuple[Stimulus, Stimulus]:
        return self.a, self.b

    def alternatives(self) -> tuple[dict, dict]:
        """The two alternatives as a trial stores them (design order a, b)."""
        a, b = (
            {"name": s.id, "file": s.file, "stimulus": s.id, "make": None} for s in self.stimuli
        )
        return a, b


@dataclass(frozen=True)
class Shown:
    """One presentation of a pair: in order "ab" (a first) or "ba"."""

    pair: Pair
    order: str

    @property
    def id(self) -> str:
        return self.pair.id

    @property
    def levels(self) -> dict[str, str]:
        return self.pair.levels


def compare_cells(design: Design, stimuli: list[Stimulus]) -> dict[tuple, dict[str, list]]:
    """The stimuli of each cell of the other factors' levels, by level of the compared factor,
    in the design's order (a stimulus without a level of it is in no pair)."""
    assert design.pairs is not None and design.pairs.compare is not None  # pairs by a factor
    name = design.pairs.compare
    cells: dict[tuple, dict[str, list[Stimulus]]] = {}
    for stimulus in stimuli:
        level = stimulus.levels.get(name)
        if level is None:
            continue
        key = tuple(sorted((k, v) for k, v in stimulus.levels.items() if k != name))
        cells.setdefault(key, {}).setdefault(level, []).append(stimulus)
    return cells


def design_pairs(design: Design) -> list[Pair]:
    """Every pair of the design's main trials, in design order (none without `pairs`)."""
    if design.pairs is None:
        return []
    if design.pairs.list is not None:
        return _listed(design.pairs.list, design.stimuli)
    assert design.pairs.compare is not None  # the one source when there is no list (Pairs)
    factor = design.factor(design.pairs.compare)
    if factor is None:
        return []
    pairs = []
    for by_level in compare_cells(design, design.stimuli).values():
        for first, second in itertools.combinations(factor.levels, 2):
            # unequal counts leave the extra stimuli out; the design checks report them
            ones, others = by_level.get(first, []), by_level.get(second, [])
            pairs += [Pair(a, b) for a, b in zip(ones, others, strict=False)]
    return pairs


def practice_pairs(design: Design) -> list[Pair]:
    """The practice pairs (`practice.pairs`, ids of practice stimuli)."""
    return _listed(design.practice.pairs or [], design.practice.stimuli)


def practice_count(design: Design) -> int:
    """How many practice trials the design has: its practice pairs in a choice design, its
    practice stimuli in a rating design (what the page says before the first trial)."""
    if design.trial == "choice":
        return len(design.practice.pairs or [])
    return len(design.practice.stimuli)


def _listed(ids: list[tuple[str, str]], stimuli: list[Stimulus]) -> list[Pair]:
    by_id = {stimulus.id: stimulus for stimulus in stimuli}
    return [Pair(by_id[a], by_id[b]) for a, b in ids if a in by_id and b in by_id]
