"""The answers a choice design's `simulate:` model gives: what the bots choose.

A bot answers a choice trial as a person does, from what it sees: the two clips, in the order
shown. The participant API names each clip by the hash of its bytes and nothing else (no
alternative, no procedure, no x), so the bot recognises the clips by their content: it hashes
the design's own clip files (each fixed-pair stimulus, and each alternative of each procedure
at each grid value, `server.design.adaptive.grid_clips`) and looks the two names up. A clip
rendered on demand while the session runs is the same file, with the same bytes, as the one
built offline, so it is recognised once it exists; an unknown name makes the bot look at the
clip folder again.

For an adaptive trial the two clips tell the bot which procedure's alternatives it sees, at
which x, and on which side the `yes_when` alternative is. Two procedures that show the same
clips (two staircases of one condition, from below and from above) look alike, as to a person;
they have the same levels, so the observer answers them alike. It answers "yes" with
P(yes | x), the psychometric function (`perceptlab.analysis.adaptive.psychometric`) with the
participant's own threshold: the declared one plus a deviation drawn once per participant.
For a fixed pair it chooses the clip of level i of the compared factor over level j with
Bradley-Terry probability w_i / (w_i + w_j). A lapse is a choice at random; a trial the bot
does not recognise is answered at random too.
"""

from __future__ import annotations

import random
from dataclasses import dataclass, field
from pathlib import Path

from perceptlab.server.design.adaptive import alternative_make, clip_file, grid_clips
from perceptlab.server.design.choice import Procedure
from perceptlab.server.design.schema import Design
from perceptlab.server.design.simulation import ChoiceSimulate


@dataclass(frozen=True)
class Sight:
    """What a bot makes of a choice trial's two clips (first shown, second shown)."""

    procedure: Procedure | None = None  # adaptive: the procedure whose alternatives they are
    x: float | None = None
    yes_position: int | None = None  # adaptive: the position (1, 2) of the yes_when clip
    levels: tuple[str | None, str | None] = (None, None)  # pairs: the compared factor's levels
    seconds: float = 0.0  # the two clips' lengths together


@dataclass
class ChoiceClips:
    """The design's choice clips, recognised by their published names (content hashes)."""

    design: Design
    clip_dir: Path
    _adaptive: dict[tuple[str, str], tuple[Procedure, float, int]] = field(default_factory=dict)
    _levels: dict[str, str | None] = field(default_factory=dict)  # pair stimuli: file -> level
    _files: dict[str, str] = field(default_factory=dict)  # published name -> file

    def __post_init__(self) -> None:
        from perceptlab.server.catalog.clips import ClipLibrary

        self._library = ClipLibrary(self.clip_dir)
        for procedure in self.design.adaptive.procedures if self.design.adaptive else []:
            a, b = procedure.alternatives
            yes_first = 1 if procedure.yes_when == a.name else 2
            for x in procedure.grid.values:
                first, second = (
                    clip_file(alternative_make(procedure, alt, x), self.design.clips)
                    for alt in (a, b)
                )
                self._adaptive.setdefault((first, second), (procedure, x, yes_first))
                self._adaptive.setdefault((second, first), (procedure, x, 3 - yes_first))
        compare = self.design.pairs.compare if self.design.pairs else None
        for stimulus in self.design.every_stimulus:
            self._levels.setdefault(stimulus.file, stimulus.levels.get(compare or "", None))
        self._look()

    def _candidates(self) -> list[str]:
        return [*self._levels, *(clip.file for clip in grid_clips(self.design))]

    def _look(self) -> None:
        """Hash the clip files there are now (each file once, again only if it changed)."""
        for file in self._candidates():
            clip = self._library.current(file)
            if clip is not None:
                self._files[clip.name] = file

    def file(self, name: str) -> str | None:
        if name not in self._files:
            self._look()  # rendered on demand since the last look
        return self._files.get(name)

    def recognise(self, names: list[str]) -> Sight | None:
        """The sight of a trial whose clips are published as `names` (first, second)."""
        files = [self.file(name) for name in names]
        if len(files) != 2 or None in files:
            return None
        seconds = sum(self._library.seconds(file) or 0.0 for file in files)
        options = self.design.choice_options
        if options.presentation == "sequential":  # the blank between the two clips
            seconds += options.gap_ms / 1000
        adaptive = self._adaptive.get((files[0], files[1]))
        if adaptive is not None:
            procedure, x, yes_position = adaptive
            return Sight(procedure, x, yes_position, seconds=seconds)
        if files[0] in self._levels and files[1] in self._levels:
            return Sight(levels=(self._levels[files[0]], self._levels[files[1]]), seconds=seconds)
        return None


@dataclass(frozen=True)
class ChoiceModel:
    design: Design
    model: ChoiceSimulate

    @classmethod
    def of(cls, design: Design) -> ChoiceModel:
        if not isinstance(design.simulate, ChoiceSimulate):
            raise ValueError(f"design '{design.slug}' declares no simulate: for choice trials")
        return cls(design, design.simulate)

    def participant(self, rng: random.Random) -> float:
        """One participant's deviation from the declared thresholds."""
        observer = self.model.observer
        return rng.gauss(0.0, observer.participant_sd) if observer is not None else 0.0

    def p_yes(self, procedure: Procedure, x: float, offset: float) -> float:
        """P(yes | x) of a participant whose thresholds are `offset` from the declared ones."""
        from perceptlab.analysis.adaptive.psychometric import psychometric

        observer = self.model.observer
        threshold = observer.threshold_of(dict(procedure.levels)) if observer else None
        if threshold is None:
            return 0.5
        declared = procedure.function
        return float(
            psychometric(
                x,
                threshold + offset,
                observer.slope,
                function=observer.function or declared.type,
                guess=declared.guess if observer.guess is None else observer.guess,
                lapse=observer.lapse,
            )
        )

    def p_first(self, sight: Sight, offset: float) -> float:
        """The probability of choosing the clip shown first."""
        if sight.procedure is not None:
            p_yes = self.p_yes(sight.procedure, sight.x, offset)
            return p_yes if sight.yes_position == 1 else 1.0 - p_yes
        ((_, worths),) = (self.model.worths or {"": {}}).items()
        first, second = (worths.get(level or "") for level in sight.levels)
        if first is None or second is None:
            return 0.5
        return self.model.lapse / 2 + (1 - self.model.lapse) * first / (first + second)

    def choose(self, sight: Sight | None, offset: float, rng: random.Random) -> int:
        """The position chosen: 1 (first shown) or 2."""
        p_first = 0.5 if sight is None else self.p_first(sight, offset)
        return 1 if rng.random() < p_first else 2


def choose(
    clips: ChoiceClips | None,
    model: ChoiceModel | None,
    names: list[str],
    offset: float,
    rng: random.Random,
) -> tuple[int, float]:
    """A bot's answer to a choice trial whose clips are published as `names` (the position
    chosen; at random without a model) and the two clips' playing time."""
    sight = clips.recognise(names) if clips is not None else None
    value = model.choose(sight, offset, rng) if model is not None else rng.choice((1, 2))
    return value, sight.seconds if sight is not None else 0.0
