"""The answers simulated participants give: what `simulate:` declares in a design.

`perceptlab simulate` (bots through the HTTP API) and `perceptlab power` read it. A rating
design declares :class:`Simulate` (ratings from a linear model); a choice design
:class:`ChoiceSimulate` (an observer's psychometric function for adaptive procedures,
Bradley-Terry worths for fixed pairs). The design's `simulate` field is :data:`SimulateModel`,
the one or the other by its keys, so an error names the model the experimenter meant.
"""

from __future__ import annotations

from typing import Annotated, Literal, cast

from pydantic import BaseModel, ConfigDict, Discriminator, Field, Tag, model_validator

Name = Annotated[str, Field(min_length=1, max_length=64, pattern=r"^[A-Za-z0-9_.-]+$")]
Level = Annotated[str, Field(min_length=1, max_length=64)]


class Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class Simulate(Strict):
    """The ratings simulated participants give (`perceptlab simulate`, `perceptlab power`).

    A trial's expected rating is `intercept` plus, for each entry of `effects`, the offset of
    the trial's levels: the key is a factor (`profile`) or an interaction (`profile:character`),
    the value maps a level (`model`) or a combination of levels in the key's order
    (`model:SD`) to its offset on the rating scale; a level left out has offset 0. Each
    participant adds a random intercept (SD `participant_sd`), each trial a residual (SD
    `residual_sd`); the sum is clipped to the scale and rounded to a point (or a slider step).
    """

    intercept: float
    effects: dict[str, dict[str, float]] = Field(default_factory=dict)
    participant_sd: float = Field(0.5, ge=0, le=1000)
    residual_sd: float = Field(1.0, ge=0, le=1000)


class Observer(Strict):
    """How a simulated participant answers adaptive choice trials.

    P(yes | x) is the psychometric function `function` (the procedure's `type` and `guess`
    unless given here) with this `slope` and `lapse` around a threshold: one number, or one
    per level of a factor of the procedures' `levels` (`{profile: {model: 9.5, SL: 10.5}}`).
    Each participant draws their own threshold, the declared one plus a normal deviation of SD
    `participant_sd` (one deviation per participant, shared by their procedures).
    """

    threshold: float | dict[Name, dict[Level, float]]
    slope: float = Field(1.0, gt=0)
    function: Literal["logistic", "normal", "weibull"] | None = None
    guess: float | None = Field(None, ge=0, lt=1)
    lapse: float = Field(0.0, ge=0, lt=1)
    participant_sd: float = Field(0.0, ge=0, le=1000)

    @model_validator(mode="after")
    def _one_factor(self) -> Observer:
        if isinstance(self.threshold, dict) and len(self.threshold) != 1:
            raise ValueError("threshold: give one number, or the thresholds of one factor")
        return self

    def threshold_of(self, levels: dict[str, str]) -> float | None:
        """The declared threshold of a procedure with these levels (None: not declared)."""
        if not isinstance(self.threshold, dict):
            return self.threshold
        ((factor, by_level),) = self.threshold.items()
        return by_level.get(levels.get(factor, ""))


def simulate_kind(value: object) -> str:
    """Which `simulate:` model a mapping is (the tag of the design's union): choice trials'
    (`observer`, `worths`) or ratings' (`intercept`, `effects`), so an error names one model."""
    # pydantic hands the discriminator the YAML's mapping or an already built model
    keys = set(value) if isinstance(value, dict) else set(type(cast(BaseModel, value)).model_fields)
    return "choice-model" if keys & {"observer", "worths"} else "rating-model"


class ChoiceSimulate(Strict):
    """The answers simulated participants give to choice trials (`perceptlab simulate`).

    observer: adaptive trials, by the psychometric function (:class:`Observer`). worths: fixed
    pairs, by Bradley and Terry's model: the clip of level i is chosen over level j of the
    compared factor with probability w_i / (w_i + w_j) (`{profile: {model: 2, SL: 1}}`), a
    `lapse` of the trials answered at random. A clip the bot does not recognise, or a level
    left out, is answered at random too.
    """

    observer: Observer | None = None
    worths: dict[Name, dict[Level, Annotated[float, Field(gt=0)]]] | None = None
    lapse: float = Field(0.0, ge=0, lt=1)

    @model_validator(mode="after")
    def _something(self) -> ChoiceSimulate:
        if self.observer is None and self.worths is None:
            raise ValueError("give 'observer' (adaptive trials) or 'worths' (pairs), or both")
        if self.worths is not None and len(self.worths) != 1:
            raise ValueError("worths: give the worths of one factor (the compared one)")
        return self


SimulateModel = Annotated[
    Annotated[Simulate, Tag("rating-model")] | Annotated[ChoiceSimulate, Tag("choice-model")],
    Discriminator(simulate_kind),
]
