"""What the HTTP API accepts and returns, apart from the tables in `models.py`."""

from __future__ import annotations

from datetime import UTC, datetime
from typing import Annotated, Any, Literal

from pydantic import (
    AfterValidator,
    BaseModel,
    ConfigDict,
    Field,
    StrictFloat,
    StrictInt,
    ValidationInfo,
    field_validator,
)
from pydantic_core import PydanticCustomError

MAX_RT_MS = 3_600_000  # an hour: anything longer is a broken clock, not a rating
# A browser's clock may be off, but not by years: beyond this a timestamp is refused (a date
# near year 9999 would overflow when converted to UTC).
CLIENT_TIME_RANGE = (datetime(2000, 1, 1, tzinfo=UTC), datetime(2200, 1, 1, tzinfo=UTC))


def _plausible(moment: datetime | None) -> datetime | None:
    if moment is None:
        return None
    if moment.tzinfo is None:  # documented as UTC
        moment = moment.replace(tzinfo=UTC)
    low, high = CLIENT_TIME_RANGE
    try:
        utc = moment.astimezone(UTC)
    except OverflowError:
        raise ValueError("the timestamp is out of range") from None
    if not low <= utc < high:
        raise ValueError(f"the timestamp must lie between {low.year} and {high.year}")
    return utc


ClientTime = Annotated[datetime | None, AfterValidator(_plausible)]


def unstorable(value: Any, where: str) -> str | None:
    """Why a text in `value` (a text, or a dict or list holding texts, keys included) cannot be
    stored, or None. PostgreSQL's text refuses the NUL character (SQLite would keep it, and a
    CSV reader stops at it); an unpaired surrogate (possible in JSON's \\u escapes) is no
    Unicode text, and neither database's driver can encode it. Either would otherwise fail in
    the database, after the request was taken, as a retryable 503 that never succeeds."""
    if isinstance(value, str):
        if "\x00" in value:
            return f"{where} contains the NUL character (\\u0000), which cannot be stored"
        if not value.isascii():
            try:
                value.encode("utf-8")
            except UnicodeEncodeError:
                return f"{where} contains an unpaired surrogate: it is not valid Unicode text"
        return None
    if isinstance(value, dict):
        for key, item in value.items():
            named = f"{where}.{key}" if unstorable(key, "") is None else f"a key of {where}"
            problem = unstorable(key, named) or unstorable(item, named)
            if problem:
                return problem
    elif isinstance(value, list):
        for item in value:
            problem = unstorable(item, where)
            if problem:
                return problem
    return None


def _storable(value: Any, info: ValidationInfo) -> Any:
    problem = unstorable(value, info.field_name or "the text")
    if problem:
        raise PydanticCustomError("invalid", problem)
    return value


# Free text from a participant or the experimenter: every one is checked before anything is
# stored, so text a database refuses gets a 422 naming the field, on both databases alike.
Storable = AfterValidator(_storable)


class Input(BaseModel):
    model_config = ConfigDict(extra="forbid")


class ParticipantCreate(Input):
    """A start request. On a panel design the participant is the panel's id (in `panel`) and
    `client_id` is the browser's own id; see `identity.py`."""

    client_id: str = Field(min_length=1, max_length=128, pattern=r"^[A-Za-z0-9_.:-]+$")
    panel: Annotated[dict[str, str], Storable] = Field(default_factory=dict, max_length=10)
    # A random secret the browser keeps (at least 128 bits): it alone resumes this session
    # through a later start. Without one the server makes it and returns it once.
    resume_secret: str | None = Field(
        None, min_length=22, max_length=128, pattern=r"^[A-Za-z0-9_-]+$"
    )
    pilot: bool = Field(False, description="a try-out: counted in no quota or cell balance")
    simulated: bool = Field(
        False, description="a bot (`perceptlab simulate`): left out of the dashboard's timing"
    )
    device_class: Literal["desktop", "touch"] | None = Field(
        None, description="what the page found: a touch screen or not (`devices:`)"
    )

    @field_validator("panel")
    @classmethod
    def _short(cls, panel: dict[str, str]) -> dict[str, str]:
        for key, value in panel.items():
            if len(key) > 64 or len(value) > 512:
                raise ValueError(f"panel parameter '{key[:64]}' is too long")
        return panel


class TrialPublic(BaseModel):
    """A trial as the participant's page sees it: no factor levels, so no condition is revealed."""

    index: int
    block: int
    practice: bool
    clip_url: str = Field(description="the clip, or a choice trial's first clip")
    clip_urls: list[str] | None = Field(
        None, description="a choice trial's two clips in the order shown; null for a rating"
    )


class CalibrationCreate(Input):
    """The screen as the participant's card match measured it."""

    px_per_cm: float = Field(ge=5, le=500, allow_inf_nan=False)
    screen_width: int = Field(ge=1, le=100_000)
    screen_height: int = Field(ge=1, le=100_000)
    device_pixel_ratio: float = Field(gt=0, le=20, allow_inf_nan=False)
    browser: Annotated[str, Storable] = Field("", max_length=512)


class ParticipantPublic(BaseModel):
    token: str
    experiment: str
    version: int
    trials: list[TrialPublic]
    answered: list[int]
    next_index: int | None
    completed: bool
    completion_code: str | None
    calibration: dict[str, Any] | None = None
    resume_secret: str | None = None  # only in the reply that created the session, if made here
    # Adaptive designs create each trial once the one before is answered: `trials` lists those
    # created so far, and the session has at most `max_trials` (progress says "of at most").
    adaptive: bool = False
    max_trials: int | None = None
    # How often the clips of trial `next_index` played, as the page reported it (`played`
    # events): a reload opens that trial's answer without playing its clips again.
    due_plays: int = 0


class EventCreate(Input):
    kind: str = Field(min_length=1, max_length=64, pattern=r"^[a-z][a-z0-9_-]*$")
    trial_index: int | None = Field(None, ge=0, le=100_000)
    detail: Annotated[dict[str, Any], Storable] = Field(default_factory=dict)
    client_time: ClientTime = None

    @field_validator("detail")
    @classmethod
    def _small(cls, detail: dict[str, Any]) -> dict[str, Any]:
        if len(str(detail)) > 2000:
            raise ValueError("detail is longer than 2000 characters")
        return detail


class ResponseCreate(Input):
    """One rating as the page sends it.

    Every field after `events` is *recorded*: stored in the `responses` table and exported,
    in this order, under these names (`value` is exported as `response`); their descriptions
    are the export's column documentation. A new recorded field is declared here, in the table
    (`models.Response`) and in a migration; the save and the export follow.
    """

    trial_index: int = Field(ge=0, le=100_000)
    idempotency_key: str = Field(min_length=8, max_length=64, pattern=r"^[A-Za-z0-9_-]+$")
    # The page's events of this trial that waited for its answer (its `played` event): stored
    # with the answer, in its transaction, so a trial costs one request (an answer sent again
    # stores them no second time).
    events: list[EventCreate] = Field(default_factory=list, max_length=8)
    # Strict: "7", " 5 " and true are not ratings. An int stays an int, so a Likert answer
    # can be told from 5.5.
    value: StrictInt | StrictFloat = Field(
        allow_inf_nan=False, description="the rating (Likert point or slider value)"
    )
    # With `scales:` in the design: every scale's rating by the scale's name (`value` is then
    # the first scale's). The export puts each in its own column, named as the scale.
    scales: Annotated[
        dict[
            Annotated[str, Field(max_length=64)],
            Annotated[StrictInt | StrictFloat, Field(allow_inf_nan=False)],
        ]
        | None,
        Storable,
    ] = Field(None, max_length=5, description="the rating on the design's scale of this name")
    rt_ms: float = Field(
        ge=0,
        le=MAX_RT_MS,
        allow_inf_nan=False,
        description="milliseconds from the moment rating became possible to the answer",
    )
    plays: int = Field(ge=1, le=100, description="how often the clip was played before the answer")
    # Playback as the browser measured it: experimenters screen playback problems with them.
    play_delay_ms: float | None = Field(
        None,
        ge=0,
        le=60_000,
        allow_inf_nan=False,
        description="from the key press to the clip's first frame on screen (the first play)",
    )
    dropped_frames: int | None = Field(
        None, ge=0, le=1_000_000, description="frames the browser dropped while playing (all plays)"
    )
    shown_at: ClientTime = Field(None, description="the trial appeared (browser clock, UTC)")
    rating_enabled_at: ClientTime = Field(
        None, description="rating became possible (browser clock, UTC)"
    )
    responded_at: ClientTime = Field(None, description="the answer was given (browser clock, UTC)")


CARRIED = ("trial_index", "idempotency_key", "events")  # what a save carries but does not record
RECORDED: tuple[str, ...] = tuple(
    name for name in ResponseCreate.model_fields if name not in CARRIED
)
"""The response fields stored and exported, in order (see :class:`ResponseCreate`)."""


class ResponsePublic(BaseModel):
    trial_index: int
    value: int | float
    received_at: datetime
    duplicate: bool = False
    next_index: int | None


class CompletionPublic(BaseModel):
    completion_code: str | None = Field(
        description="null while the session is held back for review (the design's `quality:`)"
    )
    completed_at: datetime
    held: bool = Field(False, description="completed, kept for review: no code, no redirect")
    redirect_url: str | None = None
    submit_url: str | None = None
    submit_fields: dict[str, str] = Field(default_factory=dict)
