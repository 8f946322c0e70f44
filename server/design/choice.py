"""Choice trials (two-alternative forced choice) and adaptive procedures, as the YAML declares them.

A choice trial plays two clips and asks which one looked more natural. Its two clips come from
fixed `pairs` of the design's stimuli, or from an adaptive procedure (`adaptive`) that chooses
the value `x` of one `make` parameter from the participant's answers so far: a transformed
up-down staircase (Levitt 1971) or QUEST+ (Watson 2017). The procedures themselves are in
`perceptlab.analysis` (pure and deterministic); `server/participation/adaptive.py` runs them.
"""

from __future__ import annotations

import builtins
import math
from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

Name = Annotated[str, Field(min_length=1, max_length=64, pattern=r"^[A-Za-z0-9_.-]+$")]
MakeValue = str | int | float
GRID_MAX = 2000  # values of one grid: more would be a typo, and a prior too large to update
# QUEST+'s likelihood table (x values x thresholds x slopes) at most: the analysis's QuestPlus
# refuses more (perceptlab.analysis.adaptive.quest.MAX_TABLE; a test keeps the two equal), and the
# design is refused when it loads, with its place in the file, not when a session starts.
QUEST_TABLE_MAX = 2_000_000


class Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class Choice(Strict):
    """How a choice trial asks: its question, and whether the clips play one after the other
    (`sequential`, with `gap_ms` of blank between them) or side by side."""

    question: str = "Which one looked more natural?"
    presentation: Literal["sequential", "side_by_side"] = "sequential"
    gap_ms: int = Field(600, ge=0, le=10_000)


class Pairs(Strict):
    """Fixed choice trials over the design's stimuli.

    compare: the factor the two clips of a pair differ in; pairs are made among stimuli with the
    same levels of every other factor, the k-th stimulus of one level (in the design's order)
    with the k-th of the other, for every two levels. list: explicit pairs of stimulus ids.
    counterbalance: each pair is shown in both orders (AB and BA); otherwise in one order
    chosen at random per participant. repetitions: how often each pair (or each order) is shown.
    """

    compare: Name | None = None
    # builtins.list: the field's own name hides the builtin inside the class body
    list: builtins.list[tuple[Name, Name]] | None = Field(None, min_length=1, max_length=10_000)
    counterbalance: bool = True
    repetitions: int = Field(1, ge=1, le=100)

    @model_validator(mode="after")
    def _one_source(self) -> Pairs:
        if (self.compare is None) == (self.list is None):
            raise ValueError("give either 'compare' (a factor) or 'list' (pairs of stimulus ids)")
        for a, b in self.list or []:
            if a == b:
                raise ValueError(f"pair [{a}, {b}] compares a stimulus with itself")
        return self


class Grid(Strict):
    """Evenly spaced values from `from` to `to` (both included) in steps of `step`."""

    model_config = ConfigDict(extra="forbid", frozen=True, populate_by_name=True)

    start: float = Field(alias="from")
    to: float
    step: float = Field(gt=0)

    @model_validator(mode="after")
    def _whole_steps(self) -> Grid:
        if self.to < self.start:
            raise ValueError(f"'to' ({self.to}) must not be below 'from' ({self.start})")
        count = (self.to - self.start) / self.step
        if abs(count - round(count)) > 1e-9 * max(1.0, count):
            raise ValueError(f"'to' - 'from' must be a whole number of steps of {self.step}")
        if round(count) + 1 > GRID_MAX:
            raise ValueError(f"the grid has {round(count) + 1} values; at most {GRID_MAX}")
        return self

    @property
    def values(self) -> list[float]:
        """The grid's values, rounded to the step's decimals (so 0.1 steps give 7.3, not
        7.300000000000001: the value goes into a clip's parameters and its file name)."""
        decimals = max(0, -math.floor(math.log10(self.step)) + 3)
        count = round((self.to - self.start) / self.step)
        return [round(self.start + i * self.step, decimals) for i in range(count + 1)]


class Alternative(Strict):
    """One of a procedure's two clips: its `make` parameters, with the procedure's parameter
    set to `x + offset` (or to a fixed `value`: a reference clip)."""

    name: Name
    make: dict[str, MakeValue]
    offset: float | None = None
    value: MakeValue | None = None

    @model_validator(mode="after")
    def _offset_or_value(self) -> Alternative:
        if (self.offset is None) == (self.value is None):
            raise ValueError("give either 'offset' (from x) or 'value' (a fixed reference)")
        return self


class Stop(Strict):
    """When a procedure ends: after `trials` trials, `reversals` reversals (staircases) or when
    the threshold's posterior SD falls below `sd` (QUEST+), whichever comes first."""

    trials: int = Field(ge=1, le=1000)
    reversals: int | None = Field(None, ge=1, le=100)
    sd: float | None = Field(None, gt=0)


class PsychometricFunction(Strict):
    """P(yes | x) = guess + (1 - guess - lapse) F(x), with F the logistic or normal CDF of
    (x - threshold) * slope, or Weibull's 1 - exp(-(x / threshold) ** slope)."""

    type: Literal["logistic", "normal", "weibull"] = "logistic"
    guess: float = Field(0.0, ge=0, lt=1)
    lapse: float = Field(0.0, ge=0, lt=1)

    @model_validator(mode="after")
    def _room(self) -> PsychometricFunction:
        if self.guess + self.lapse >= 1:
            raise ValueError("guess + lapse must be below 1")
        return self


class ProcedureBase(Strict):
    """What every adaptive procedure declares: the parameter it varies, the values it may take,
    its two alternatives and which one counts as "yes"."""

    name: Name
    parameter: Name = Field(description="the make key whose value is x")
    grid: Grid
    levels: dict[Name, Annotated[str, Field(min_length=1, max_length=64)]] = Field(
        default_factory=dict, description="factor levels recorded with each of its trials"
    )
    alternatives: tuple[Alternative, Alternative]
    # not `yes:`, which YAML reads as the boolean true
    yes_when: Name = Field(description="the alternative whose choice counts as yes")
    function: PsychometricFunction = PsychometricFunction()

    @model_validator(mode="after")
    def _alternatives(self) -> ProcedureBase:
        names = [alternative.name for alternative in self.alternatives]
        if names[0] == names[1]:
            raise ValueError(f"the two alternatives have the same name {names[0]!r}")
        if self.yes_when not in names:
            raise ValueError(
                f"yes_when: {self.yes_when!r} is not an alternative ({', '.join(names)})"
            )
        for alternative in self.alternatives:
            if self.parameter in alternative.make:
                raise ValueError(
                    f"alternative {alternative.name!r}: leave '{self.parameter}' out of make "
                    "(the procedure sets it)"
                )
        return self


class Staircase(ProcedureBase):
    """A transformed up-down staircase: `down` yes answers in a row move x one step down, `up`
    no answers in a row one step up; `steps` is the step after 0, 1, ... reversals."""

    method: Literal["staircase"]
    start: float
    up: int = Field(1, ge=1, le=5)
    down: int = Field(1, ge=1, le=5)
    steps: list[float] = Field(min_length=1, max_length=20)
    stop: Stop

    @model_validator(mode="after")
    def _on_grid(self) -> Staircase:
        if not self.grid.start <= self.start <= self.grid.to:
            raise ValueError(f"start {self.start} is outside the grid")
        if any(step <= 0 for step in self.steps):
            raise ValueError("steps must be positive")
        if self.stop.sd is not None:
            raise ValueError("stop.sd is a QUEST+ rule; a staircase stops by trials or reversals")
        return self


class Quest(ProcedureBase):
    """QUEST+: x chosen to minimize the expected entropy of the posterior over (threshold,
    slope), a uniform prior on the grids `thresholds` x `slopes`."""

    method: Literal["quest"]
    thresholds: Grid
    slopes: list[Annotated[float, Field(gt=0)]] = Field(min_length=1, max_length=50)
    stop: Stop

    @model_validator(mode="after")
    def _rules(self) -> Quest:
        if self.stop.reversals is not None:
            raise ValueError("stop.reversals is a staircase rule; QUEST+ stops by trials or sd")
        size = len(self.grid.values) * len(self.thresholds.values) * len(set(self.slopes))
        if size > QUEST_TABLE_MAX:
            raise ValueError(
                f"grid x thresholds x slopes has {size} combinations, more than "
                f"{QUEST_TABLE_MAX}: use coarser grids"
            )
        return self


Procedure = Annotated[Staircase | Quest, Field(discriminator="method")]


class Adaptive(Strict):
    """Adaptive choice trials: the procedures run interleaved, each trial given by one of those
    still running (`random`: drawn from the participant's seed; `cycle`: in turn); the session
    ends when all have stopped."""

    interleave: Literal["random", "cycle"] = "random"
    procedures: list[Procedure] = Field(min_length=1, max_length=20)

    @model_validator(mode="after")
    def _unique(self) -> Adaptive:
        names = [procedure.name for procedure in self.procedures]
        repeated = sorted({name for name in names if names.count(name) > 1})
        if repeated:
            raise ValueError(f"procedure names must be unique; repeated: {', '.join(repeated)}")
        return self

    @property
    def max_trials(self) -> int:
        return sum(procedure.stop.trials for procedure in self.procedures)
