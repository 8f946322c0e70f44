"""The ratings a design's `simulate:` model gives: one generator for the bots and for power.

`perceptlab simulate` (bots through the HTTP API) and `perceptlab power` (datasets made
offline) both draw from :class:`RatingModel`, so a power estimate is about the very data the
bots would produce. The model is the one `Simulate` in the design schema documents: a trial's
rating is ``intercept + sum of its levels' offsets + participant intercept + residual``,
clipped to the scale and rounded to a point (Likert) or a step (slider). Nothing here imports
the analysis.
"""

from __future__ import annotations

import random
from collections.abc import Iterator
from dataclasses import dataclass

from perceptlab.server.design.schedule import between_cells, schedule
from perceptlab.server.design.schema import Design, LikertScale, Simulate


@dataclass(frozen=True)
class RatingModel:
    design: Design
    model: Simulate

    @classmethod
    def of(cls, design: Design) -> RatingModel:
        if design.simulate is None:
            raise ValueError(f"design '{design.slug}' declares no simulate: section")
        if not isinstance(design.simulate, Simulate):  # observer or worths: bots only
            raise ValueError(f"design '{design.slug}' simulates choices, not ratings")
        return cls(design, design.simulate)

    def mean(self, levels: dict[str, str]) -> float:
        """The expected rating of a trial with these levels, before clipping and rounding."""
        total = self.model.intercept
        for key, offsets in self.model.effects.items():
            cell = ":".join(str(levels.get(name, "")) for name in key.split(":"))
            total += offsets.get(cell, 0.0)
        return total

    def participant(self, rng: random.Random) -> float:
        """One participant's random intercept."""
        return rng.gauss(0.0, self.model.participant_sd)

    def rating(self, levels: dict[str, str], offset: float, rng: random.Random) -> int | float:
        """A rating the scale accepts: an int for a Likert point, a step for a slider."""
        return on_scale(
            self.design, self.mean(levels) + offset + rng.gauss(0, self.model.residual_sd)
        )


def on_scale(design: Design, value: float) -> int | float:
    """``value`` clipped to the design's scale and rounded to a point or a slider step."""
    scale = design.first_scale
    if isinstance(scale, LikertScale):
        return int(min(scale.points, max(1, round(value))))
    # a step of the slider: the nearest, but never past the last step within the range
    last = (scale.max - scale.min) // scale.step
    steps = min(last, max(0, round((value - scale.min) / scale.step)))
    return scale.min + steps * scale.step


@dataclass(frozen=True)
class Slot:
    """A participant's place in a simulated dataset: number, between cell, main trials."""

    participant: int
    between: dict[str, str]
    trials: list[tuple[str, dict[str, str]]]  # each main trial's stimulus and levels (practice
    # and catch trials left out)


def slots(design: Design, participants: int, seed: int = 1) -> list[Slot]:
    """The participants' schedules, assigned to the between cells in turn as the server
    balances them (``perceptlab schedule`` does the same)."""
    cells = between_cells(design)
    out = []
    for number in range(1, participants + 1):
        between = cells[(number - 1) % len(cells)]
        planned = schedule(design, seed + number - 1, between)
        trials = [(t.stimulus, t.levels) for t in planned if not t.practice and not t.catch]
        out.append(Slot(number, between, trials))
    return out


def ratings(model: RatingModel, people: list[Slot], rng: random.Random) -> Iterator[dict]:
    """One row per main trial (participant, stimulus, the factors' levels, response): a tidy
    dataset as the export gives it, ready for the design's analysis (a mixed model's
    `stimulus` term included)."""
    # With several scales the model is the first's, in `response` and in its own column.
    named = [model.design.scales[0].name] if model.design.scales else []
    for slot in people:
        offset = model.participant(rng)
        for stimulus, levels in slot.trials:
            rating = model.rating(levels, offset, rng)
            yield {
                "participant": slot.participant,
                "stimulus": stimulus,
                **levels,
                "response": rating,
                **dict.fromkeys(named, rating),
            }
