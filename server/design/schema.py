"""The experiment design: what an experimenter writes in `experiments/NAME.yaml`.

These pydantic models are the single source of truth for the YAML format: `perceptlab schema`
prints their JSON Schema, `perceptlab validate` checks a file against them (see `design_file.py`
for loading with line and column numbers), and the scheduler and the participant pages read them.
Every model forbids unknown keys so that a typo is an error, not a silently ignored setting.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from typing import Annotated, Any, Literal

from perceptlab.analysis.anova.contrast_spec import parse_contrast
from perceptlab.analysis.mixed.random_spec import parse_random
from perceptlab.analysis.options import (
    Adjustment,
    ContrastAdjustment,
    DdfMethod,
    ErrorModel,
    Model,
)
from perceptlab.server.design.choice import Adaptive, Choice, Pairs
from perceptlab.server.design.participation import ParticipantOptions
from perceptlab.server.design.quality import Quality
from perceptlab.server.design.simulation import Simulate, SimulateModel  # noqa: F401 (re-exported)
from pydantic import AfterValidator, BaseModel, ConfigDict, Field, field_validator, model_validator

SLUG_PATTERN = r"^[a-z0-9][a-z0-9-]{0,62}$"
Name = Annotated[str, Field(min_length=1, max_length=64, pattern=r"^[A-Za-z0-9_.-]+$")]
Level = Annotated[str, Field(min_length=1, max_length=64)]
MakeValue = str | int | float


class Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class Factor(Strict):
    """An independent variable: its levels, and whether it varies within or between participants."""

    name: Name
    levels: list[Level] = Field(min_length=2)
    type: Literal["within", "between"] = "within"

    @field_validator("levels")
    @classmethod
    def _unique_levels(cls, levels: list[str]) -> list[str]:
        duplicates = sorted({level for level in levels if levels.count(level) > 1})
        if duplicates:
            raise ValueError(f"levels must be unique; repeated: {', '.join(duplicates)}")
        return levels


class Stimulus(Strict):
    """One clip with its factor levels. `make` holds the clip generator's parameters."""

    id: Name
    file: Annotated[str, Field(min_length=1, max_length=255)]
    levels: dict[str, Level] = Field(default_factory=dict)
    make: dict[str, MakeValue] = Field(default_factory=dict)


class CatchTrial(Stimulus):
    """A clip with an instructed answer (e.g. "press 1 now"), placed at random among the trials.

    It is answered like any trial; a response off by more than `tolerance` fails it."""

    answer: int | float  # an int stays an int, as a Likert answer must be
    tolerance: float = Field(0, ge=0)


class LikertScale(Strict):
    """A k-point rating answered with the digit keys 1..k or a click."""

    type: Literal["likert"]
    points: int = Field(7, ge=2, le=9)
    anchors: dict[int, str] = Field(default_factory=dict)
    question: str = "How natural did the motion look?"

    @model_validator(mode="after")
    def _anchors_on_scale(self) -> LikertScale:
        off = [point for point in self.anchors if not 1 <= point <= self.points]
        if off:
            raise ValueError(f"anchor {off[0]} is not a point of a {self.points}-point scale")
        return self

    def accepts(self, value: float) -> bool:
        # An int, not 5.0: the page sends the point pressed; anything else is not a Likert answer.
        return isinstance(value, int) and not isinstance(value, bool) and 1 <= value <= self.points

    @property
    def bounds(self) -> tuple[int, int]:
        """The lowest and highest answer."""
        return 1, self.points


class SliderScale(Strict):
    """A continuous rating moved with the mouse or the arrow keys and confirmed with Enter."""

    type: Literal["slider"]
    min: int = 0
    max: int = 100
    step: int = Field(1, ge=1)
    labels: tuple[str, str] = ("not genuine", "genuine")
    question: str = "How genuine did the smile look?"
    require_movement: bool = True

    @model_validator(mode="after")
    def _range(self) -> SliderScale:
        if self.max <= self.min:
            raise ValueError(f"max ({self.max}) must be greater than min ({self.min})")
        return self

    def accepts(self, value: float) -> bool:
        return self.min <= value <= self.max

    @property
    def bounds(self) -> tuple[int, int]:
        """The lowest and highest answer."""
        return self.min, self.max


Scale = Annotated[LikertScale | SliderScale, Field(discriminator="type")]


class NamedLikertScale(LikertScale):
    """One of several scales (`scales:`): its name is its column in the export."""

    name: Name


class NamedSliderScale(SliderScale):
    """One of several scales (`scales:`): its name is its column in the export."""

    name: Name


NamedScale = Annotated[NamedLikertScale | NamedSliderScale, Field(discriminator="type")]


class Playback(Strict):
    """How clips play: started by the participant, rated only once they have ended."""

    self_initiated: bool = True
    start_key: Literal["Space", "Enter"] = "Space"
    replays: bool = False
    max_plays: int = Field(3, ge=1, le=20)


class Blocks(Strict):
    """How trials are grouped into blocks and how the blocks are ordered.

    `by` makes one block per level of a factor; `lists` names blocks explicitly; neither puts all
    stimuli in one block. The block sequence is repeated `repetitions` times.
    """

    by: Name | None = None
    lists: dict[Name, list[Name]] | None = None
    order: Literal["random", "fixed", "alternate"] = "random"
    repetitions: int = Field(1, ge=1, le=100)
    shuffle: bool = True

    @model_validator(mode="after")
    def _one_grouping(self) -> Blocks:
        if self.by is not None and self.lists is not None:
            raise ValueError("give either 'by' or 'lists', not both")
        return self


class Practice(Strict):
    """Practice trials shown first; stored like any trial and flagged `practice`."""

    stimuli: list[Stimulus] = Field(default_factory=list)
    shuffle: bool = False
    pairs: list[tuple[Name, Name]] | None = Field(
        None, description="choice trials: the practice stimuli shown as these pairs of ids"
    )


class Clips(Strict):
    """Where the clips are (relative to the YAML file) and how they are rendered."""

    dir: str | None = None
    fps: int = Field(30, ge=1, le=1000)
    width: int = Field(320, ge=16, le=4096)
    height: int = Field(240, ge=16, le=4096)


class CustomPanel(Strict):
    """A panel of your own: which URL parameter carries the participant id, which others to
    keep, and where to send participants at the end ({code}, {participant} and any kept
    parameter are filled in)."""

    id_param: Name
    params: list[Name] = Field(default_factory=list, max_length=10)
    completion_url: Annotated[str, Field(pattern=r"^https?://", max_length=1000)]


class Assignment(Strict):
    """Between-participant assignment: to the least-filled cell, counting completed sessions and
    sessions that can still finish: started less than `session_timeout_minutes` ago and active
    (started, answered or sent an event) less than `idle_minutes` ago. Pilot sessions never
    count. `quota` caps each cell's completed sessions: when every cell is full the study
    closes, and a session whose cell filled up while it ran cannot complete."""

    session_timeout_minutes: int = Field(60, ge=1, le=10_000)
    idle_minutes: int = Field(10, ge=1, le=10_000)
    quota: int | None = Field(None, ge=1, le=100_000)


class Exclusions(Strict):
    """Who is left out of the analysis, and why; nothing is ever deleted.

    completed_only: sessions that did not reach the end. max_failed_catch: more failed catch
    trials than this. require_played: a rating given without the clip having played to its end.
    min_median_rt_ms: a median rt below this (clicking through). zero_variance: the same rating
    for every trial. same_device: a later id on a device (address and browser) already seen.
    """

    completed_only: bool = True
    max_failed_catch: int | None = Field(0, ge=0)
    require_played: bool = True
    min_median_rt_ms: float | None = Field(None, ge=0)
    zero_variance: bool = False
    same_device: bool = False


class Calibration(Strict):
    """Clips at a physical size: the participant matches a credit card drawn on the screen,
    which gives pixels per centimetre; each clip is then shown `clip_width_cm` wide."""

    clip_width_cm: float = Field(gt=0, le=100)


def _contrast_form(text: str) -> str:
    parse_contrast(text)  # raises ValueError saying what is wrong
    return text


def _random_form(text: str) -> str:
    parse_random(text)
    return text


# Written as for `perceptlab analyze --contrast` and `--random`, read by the analysis's own
# (pure Python) parsers; checks.py matches their factors against the design's.
Contrast = Annotated[str, Field(min_length=1, max_length=2000), AfterValidator(_contrast_form)]
RandomTerm = Annotated[str, Field(min_length=1, max_length=200), AfterValidator(_random_form)]


class Analysis(Strict):
    """The analysis the experimenter declares in advance (run by `perceptlab analyze SLUG` and
    the dashboard's report; `perceptlab.server.planning.analysis_plan` turns it into the call).

    model: the post hocs' error model, `multivariate` (afex's default), `univariate` (aov
    strata, Satterthwaite df), or `mixed` (a trial-level linear mixed model with `random`
    terms, e.g. [participant, stimulus] or "head_motion | participant" for a slope).
    error: `separate` (each within effect against its own error) or `pooled` (one
    participant x cell residual, `aov(y ~ ... + Error(participant))`).
    contrasts: planned contrasts written as for `perceptlab analyze --contrast`
    (`duration=poly`, `profile=model vs SL:1,0,-1,0,0`), under the post hocs' error model;
    contrast_adjust: their correction within each family. ddf: the mixed model's denominator
    df, `satterthwaite` (lmerTest) or `kenward-roger` (pbkrtest).
    """

    dv: Name = Field(
        "response", description="response, rt_ms, or (with `scales:`) the name of a scale"
    )
    within: list[Name] = Field(default_factory=list)
    between: list[Name] = Field(default_factory=list)
    observed: list[Name] = Field(default_factory=list)
    posthoc: list[str] = Field(default_factory=list)
    simple: list[Name] | Literal["all"] = Field(
        default_factory=list,
        description="For the interaction post hocs: compare these factors within each level "
        "of the effect's other factors (simple effects) instead of all cells pairwise; 'all' "
        "for every factor of the effect.",
    )
    adjust: Adjustment = "bonferroni"
    model: Model | None = None
    error: ErrorModel = "separate"
    random: list[RandomTerm] = Field(default_factory=list)
    contrasts: list[Contrast] = Field(
        default_factory=list,
        description="Planned contrasts: 'duration=poly' (trends), 'duration|character=poly2', "
        "or custom weights per level in the design's order, 'profile=model vs SL:1,0,-1,0,0'.",
    )
    contrast_adjust: ContrastAdjustment = "none"
    ddf: DdfMethod = "satterthwaite"
    exclusions: Exclusions = Exclusions()

    @model_validator(mode="after")
    def _model_and_error(self) -> Analysis:
        if self.error == "pooled" and self.model in ("multivariate", "mixed"):
            raise ValueError("error: pooled is a univariate model; leave model out")
        if self.random and self.model != "mixed":
            raise ValueError("random terms need model: mixed")
        if self.ddf != "satterthwaite" and self.model != "mixed":
            raise ValueError("ddf is a choice of model: mixed")
        return self


class Design(Strict, ParticipantOptions):
    """An experiment design, as read from one YAML file (the participant's side of it:
    `participation.py`)."""

    slug: Annotated[str, Field(pattern=SLUG_PATTERN)]
    title: Annotated[str, Field(min_length=1, max_length=200)]
    description: str = ""
    consent: str = Field("", description="Markdown; HTML in it is shown as text.")
    instructions: str = Field("", description="Markdown; HTML in it is shown as text.")
    end_message: str = "Thank you for taking part."
    completion_code: Annotated[str, Field(pattern=r"^[A-Za-z0-9_-]{1,64}$")] | None = None
    target_participants: int = Field(1, ge=1, le=100_000)
    trial: Literal["rating", "choice"] = Field(
        "rating",
        description="rating: each trial rates one clip on `scale`; choice: each trial plays two "
        "clips and asks which one (`choice`), from `pairs` of stimuli or `adaptive` procedures",
    )
    choice: Choice | None = None
    pairs: Pairs | None = None
    adaptive: Adaptive | None = None
    scale: Scale | None = Field(None, description="The rating scale (or `scales`, not both).")
    scales: list[NamedScale] | None = Field(
        None,
        min_length=2,
        max_length=5,
        description="Several scales rating each clip in one trial, each exported in the "
        "column of its name; `value` (the export's `response`) is the first scale's.",
    )
    playback: Playback = Playback()
    factors: list[Factor] = Field(default_factory=list)
    stimuli: list[Stimulus] = Field(default_factory=list)
    stimuli_file: str | None = Field(
        None, description="CSV with columns id, file, one per factor, and make.<key> columns."
    )
    blocks: Blocks = Blocks()
    practice: Practice = Practice()
    catch_trials: list[CatchTrial] = Field(default_factory=list, max_length=100)
    clips: Clips = Clips()
    calibration: Calibration | None = None
    analysis: Analysis | None = None
    recruitment: Literal["link", "prolific", "mturk", "custom"] = "link"
    custom_panel: CustomPanel | None = None
    exclude_participants_of: list[Annotated[str, Field(pattern=SLUG_PATTERN)]] = Field(
        default_factory=list
    )
    assignment: Assignment = Assignment()
    quality: Quality | None = Field(
        None, description="Rules that hold a junk session back from its completion code."
    )
    simulate: SimulateModel | None = None

    @model_validator(mode="after")
    def _stimuli_source(self) -> Design:
        if self.stimuli and self.stimuli_file:
            raise ValueError("give either 'stimuli' or 'stimuli_file', not both")
        if not self.stimuli and not self.stimuli_file and self.adaptive is None:
            raise ValueError("the design needs 'stimuli' (a list) or 'stimuli_file' (a CSV)")
        if self.trial == "choice":
            self._check_choice()
        else:
            for key in ("choice", "pairs", "adaptive"):
                if getattr(self, key) is not None:
                    raise ValueError(f"'{key}' belongs to choice trials: add 'trial: choice'")
            if self.scale is not None and self.scales is not None:
                raise ValueError("give either 'scale' or 'scales', not both")
            if self.scale is None and self.scales is None:
                raise ValueError(
                    "the design needs 'scale' (one) or 'scales' (a list of named scales)"
                )
        if (self.recruitment == "custom") != (self.custom_panel is not None):
            raise ValueError("recruitment 'custom' and 'custom_panel' go together")
        return self

    def _check_choice(self) -> None:
        if self.scale is not None or self.scales is not None:
            raise ValueError("a choice trial is answered by choosing a clip: leave 'scale' out")
        if self.pairs is None and self.adaptive is None:
            raise ValueError("choice trials need 'pairs' (of stimuli) or 'adaptive' procedures")
        if self.pairs is None and (self.stimuli or self.stimuli_file):
            raise ValueError("stimuli of a choice design are shown in 'pairs': declare them")

    @property
    def first_scale(self) -> LikertScale | SliderScale:
        """The scale of `value` (the export's `response`): the only one, or the first of
        `scales`. A choice trial's value is the position of the clip chosen, 1 (the first
        shown) or 2: a two-point scale."""
        if self.trial == "choice":
            return LikertScale(type="likert", points=2, question=self.choice_options.question)
        if self.scales is not None:
            return self.scales[0]
        assert self.scale is not None  # one of them is set (_one_way_to_rate)
        return self.scale

    @property
    def choice_options(self) -> Choice:
        return self.choice or Choice()

    @property
    def within(self) -> list[Factor]:
        return [factor for factor in self.factors if factor.type == "within"]

    @property
    def between(self) -> list[Factor]:
        return [factor for factor in self.factors if factor.type == "between"]

    def factor(self, name: str) -> Factor | None:
        return next((factor for factor in self.factors if factor.name == name), None)

    @property
    def stimulus_sources(self) -> list[tuple[tuple[str, ...], Sequence[Stimulus]]]:
        """Every list of clips, with its place in the YAML: main, practice, catch trials."""
        return [
            (("stimuli",), self.stimuli),
            (("practice", "stimuli"), self.practice.stimuli),
            (("catch_trials",), self.catch_trials),
        ]

    @property
    def every_stimulus(self) -> list[Stimulus]:
        return [stimulus for _, stimuli in self.stimulus_sources for stimulus in stimuli]


def json_schema() -> dict[str, Any]:
    """The JSON Schema of the YAML format, for editors that complete and check YAML."""
    schema = Design.model_json_schema()
    schema["$schema"] = "https://json-schema.org/draft/2020-12/schema"
    schema["title"] = "perceptlab experiment design"
    return schema


def is_slug(text: str) -> bool:
    return re.fullmatch(SLUG_PATTERN, text) is not None
