"""Questionnaire items a design asks before and/or after the trials (`questions:`): e.g. age,
gender, handedness, corrected vision. Each item is one of four kinds; an answer is checked
against its item on the server (`server/participation/answers.py`) as strictly as a rating.
"""

from __future__ import annotations

import re
from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

Name = Annotated[str, Field(min_length=1, max_length=64, pattern=r"^[A-Za-z0-9_]+$")]
Text = Annotated[str, Field(min_length=1, max_length=500)]


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class Option(_Strict):
    value: Name
    label: Text


class Question(_Strict):
    """One item. `choice`: one of `options`; `number`: a whole number from `min` to `max`;
    `likert`: a point of a `points`-point scale with `anchors`; `text`: a short answer of at
    most `max_length` characters. `when`: before the instructions or after the last trial."""

    name: Name
    text: Text
    type: Literal["choice", "number", "likert", "text"]
    when: Literal["before", "after"] = "before"
    required: bool = True
    options: list[Option] = Field(default_factory=list, max_length=20)
    min: int | None = None
    max: int | None = None
    points: int = Field(7, ge=2, le=11)
    anchors: dict[int, str] = Field(default_factory=dict)
    max_length: int = Field(100, ge=1, le=1000)

    @model_validator(mode="after")
    def _fits_its_type(self) -> Question:
        if self.type == "choice":
            if len(self.options) < 2:
                raise ValueError(f"question '{self.name}': a choice needs at least 2 options")
            values = [option.value for option in self.options]
            if len(set(values)) != len(values):
                raise ValueError(f"question '{self.name}': option values must be unique")
        elif self.options:
            raise ValueError(f"question '{self.name}': only a choice has options")
        if self.type == "number":
            if self.min is None or self.max is None:
                raise ValueError(f"question '{self.name}': a number needs min and max")
            if self.max <= self.min:
                raise ValueError(f"question '{self.name}': max must be greater than min")
        off = [point for point in self.anchors if not 1 <= point <= self.points]
        if off:
            raise ValueError(f"question '{self.name}': anchor {off[0]} is not on the scale")
        return self

    def check(self, value: object) -> str:
        """The answer as stored (text), or a ValueError saying what is wrong with it."""
        if value is None or value == "":
            if self.required:
                raise ValueError("an answer is required")
            return ""
        if self.type == "choice":
            if value not in [option.value for option in self.options]:
                raise ValueError("is not one of the options")
            return str(value)
        if self.type in ("number", "likert"):
            low, high = (self.min, self.max) if self.type == "number" else (1, self.points)
            assert low is not None and high is not None  # a number has both (_fits_its_type)
            number = value if isinstance(value, int) and not isinstance(value, bool) else None
            if isinstance(value, str) and re.fullmatch(r"-?\d{1,9}", value.strip()):
                number = int(value)
            if number is None or not low <= number <= high:
                raise ValueError(f"must be a whole number from {low} to {high}")
            return str(number)
        text = str(value).strip() if isinstance(value, str) else None
        if text is None or len(text) > self.max_length:
            raise ValueError(f"must be a text of at most {self.max_length} characters")
        return text


class QuestionOptions(_Strict):
    questions: list[Question] = Field(
        default_factory=list,
        max_length=50,
        description="Questionnaire items asked before the instructions or after the last "
        "trial (choice, number, likert, text); exported by `perceptlab participants SLUG`.",
    )

    @model_validator(mode="after")
    def _unique_names(self) -> QuestionOptions:
        names = [question.name for question in self.questions]
        repeated = sorted({name for name in names if names.count(name) > 1})
        if repeated:
            raise ValueError(f"questions: names must be unique; repeated: {', '.join(repeated)}")
        return self
