"""Database tables. Schemas for the API live apart, in `schemas.py`.

An experiment (slug) has versions, one per distinct design text; a participant belongs to one
version for good, so editing a design never changes data already collected. Trials are written
when a participant starts (the schedule is also reproducible from the stored seed), and each trial
has at most one response.
"""

from __future__ import annotations

from datetime import UTC, datetime
from typing import Any

from sqlalchemy import (
    JSON,
    Boolean,
    DateTime,
    Float,
    ForeignKey,
    Integer,
    String,
    Text,
    TypeDecorator,
    UniqueConstraint,
)
from sqlalchemy.orm import DeclarativeBase, Mapped, mapped_column, relationship


def utcnow() -> datetime:
    return datetime.now(UTC)


class UTCDateTime(TypeDecorator):
    """A timestamp that is always timezone-aware UTC, also on SQLite (which drops the zone)."""

    impl = DateTime(timezone=True)
    cache_ok = True

    def process_bind_param(self, value: datetime | None, _dialect) -> datetime | None:
        return value.astimezone(UTC) if value is not None and value.tzinfo else value

    def process_result_value(self, value: datetime | None, _dialect) -> datetime | None:
        if value is None:
            return None
        return value.replace(tzinfo=UTC) if value.tzinfo is None else value.astimezone(UTC)


class Base(DeclarativeBase):
    type_annotation_map = {dict[str, Any]: JSON, list[dict[str, Any]]: JSON, datetime: UTCDateTime}


class Experiment(Base):
    __tablename__ = "experiments"

    id: Mapped[int] = mapped_column(primary_key=True)
    slug: Mapped[str] = mapped_column(String(64), unique=True)
    # Bumped by every new participant: the row lock serialises between-level assignment.
    starts: Mapped[int] = mapped_column(Integer, default=0, server_default="0")
    # open | paused | closed (`recruiting.py`): whether new participants may start.
    recruiting: Mapped[str] = mapped_column(String(8), default="open", server_default="open")
    created_at: Mapped[datetime] = mapped_column(default=utcnow)
    versions: Mapped[list[ExperimentVersion]] = relationship(back_populates="experiment")


class ExperimentVersion(Base):
    __tablename__ = "experiment_versions"
    __table_args__ = (
        UniqueConstraint("experiment_id", "number"),
        UniqueConstraint("experiment_id", "sha256"),
    )

    id: Mapped[int] = mapped_column(primary_key=True)
    experiment_id: Mapped[int] = mapped_column(ForeignKey("experiments.id"))
    number: Mapped[int] = mapped_column(Integer)
    sha256: Mapped[str] = mapped_column(String(64))
    title: Mapped[str] = mapped_column(String(200))
    text: Mapped[str] = mapped_column(Text)
    design: Mapped[dict[str, Any]]
    # The clips the version serves, pinned by content when it was recorded (`catalog/pins.py`):
    # design file → published digest, and the folder they were in. None: recorded before pins.
    clip_dir: Mapped[str | None] = mapped_column(Text)
    clip_pins: Mapped[dict[str, Any] | None] = mapped_column(JSON(none_as_null=True))
    created_at: Mapped[datetime] = mapped_column(default=utcnow)
    experiment: Mapped[Experiment] = relationship(back_populates="versions")


class Participant(Base):
    __tablename__ = "participants"
    __table_args__ = (UniqueConstraint("version_id", "client_id"),)

    id: Mapped[int] = mapped_column(primary_key=True)
    version_id: Mapped[int] = mapped_column(ForeignKey("experiment_versions.id"), index=True)
    token: Mapped[str] = mapped_column(String(64), unique=True)
    client_id: Mapped[str] = mapped_column(String(128))
    seed: Mapped[int] = mapped_column(Integer)
    between: Mapped[dict[str, Any]]
    user_agent: Mapped[str] = mapped_column(String(512), default="")
    panel: Mapped[dict[str, Any]] = mapped_column(default=dict)
    # A hash of the address and browser: the same device under two ids can be screened out.
    device: Mapped[str] = mapped_column(String(32), default="", server_default="")
    # A keyed hash of the address alone: how many places one address holds (`address_places.py`).
    address: Mapped[str] = mapped_column(String(32), default="", server_default="")
    # The id the browser keeps (for a panel design `client_id` is the panel's id instead), and
    # the earlier participant of the experiment who started in that browser under another id.
    browser_id: Mapped[str] = mapped_column(String(128), default="", server_default="", index=True)
    same_browser_as: Mapped[int | None] = mapped_column(Integer)
    # SHA-256 of the secret the starting browser holds: only it can resume the session.
    resume_hash: Mapped[str | None] = mapped_column(String(64))
    # A pilot (a try-out without the panel's id): never counted in quotas or cell balance.
    pilot: Mapped[bool] = mapped_column(Boolean, default=False, server_default="0")
    # A bot (`perceptlab simulate`): analysed like anyone, left out of the dashboard's timing.
    simulated: Mapped[bool] = mapped_column(Boolean, default=False, server_default="0")
    calibration: Mapped[dict[str, Any] | None]
    started_at: Mapped[datetime] = mapped_column(default=utcnow)
    completed_at: Mapped[datetime | None]
    completion_code: Mapped[str | None] = mapped_column(String(64))
    # Why the design's `quality:` rules held the code back, decided at the completion (None:
    # given). A held session takes no place in a quota until the experimenter includes it.
    held_reason: Mapped[str | None] = mapped_column(Text)
    # The least time the session's clips take to play once each (a completion needs it).
    min_seconds: Mapped[float | None] = mapped_column(Float)
    # The page's latest heartbeat (it beats while it is open and visible), for the dashboard.
    last_seen_at: Mapped[datetime | None]
    # Set when the participant stopped and withdrew under `withdrawal: keep` (under `delete`
    # the row is erased instead).
    withdrawn_at: Mapped[datetime | None]
    # "desktop" or "touch", as the page found it (a design's `devices:` admits some).
    device_class: Mapped[str | None] = mapped_column(String(16))
    version: Mapped[ExperimentVersion] = relationship()


class Trial(Base):
    __tablename__ = "trials"
    __table_args__ = (UniqueConstraint("participant_id", "index"),)

    id: Mapped[int] = mapped_column(primary_key=True)
    participant_id: Mapped[int] = mapped_column(ForeignKey("participants.id"))
    index: Mapped[int] = mapped_column(Integer)
    block: Mapped[int] = mapped_column(Integer)
    stimulus: Mapped[str] = mapped_column(String(64))
    levels: Mapped[dict[str, Any]]
    practice: Mapped[bool] = mapped_column(Boolean)
    catch: Mapped[bool] = mapped_column(Boolean, default=False, server_default="0")
    # A choice trial's two clips in design order (a, b), each {"name", "file", "stimulus",
    # "make"}, and which was shown first ("ab" or "ba"); None for a rating trial.
    alternatives: Mapped[list[dict[str, Any]] | None]
    order: Mapped[str | None] = mapped_column(String(2))
    # The adaptive procedure that chose this trial, and its value x (None for fixed trials).
    procedure: Mapped[str | None] = mapped_column(String(64))
    x: Mapped[float | None] = mapped_column(Float)


class Response(Base):
    __tablename__ = "responses"

    id: Mapped[int] = mapped_column(primary_key=True)
    trial_id: Mapped[int] = mapped_column(ForeignKey("trials.id"), unique=True)
    participant_id: Mapped[int] = mapped_column(ForeignKey("participants.id"), index=True)
    idempotency_key: Mapped[str] = mapped_column(String(64))
    value: Mapped[float] = mapped_column(Float)
    rt_ms: Mapped[float] = mapped_column(Float)
    plays: Mapped[int] = mapped_column(Integer)
    play_delay_ms: Mapped[float | None] = mapped_column(Float)
    dropped_frames: Mapped[int | None] = mapped_column(Integer)
    shown_at: Mapped[datetime | None]
    rating_enabled_at: Mapped[datetime | None]
    responded_at: Mapped[datetime | None]
    received_at: Mapped[datetime] = mapped_column(default=utcnow)
    # Every scale's rating when the design rates each clip on several (`scales:`); `value` is
    # then the first scale's.
    scales: Mapped[dict[str, Any] | None]


class Event(Base):
    __tablename__ = "events"

    id: Mapped[int] = mapped_column(primary_key=True)
    participant_id: Mapped[int] = mapped_column(ForeignKey("participants.id"), index=True)
    trial_index: Mapped[int | None] = mapped_column(Integer)
    kind: Mapped[str] = mapped_column(String(64))
    detail: Mapped[dict[str, Any]]
    client_time: Mapped[datetime | None]
    received_at: Mapped[datetime] = mapped_column(default=utcnow)


class Decision(Base):
    """The experimenter's include or exclude of one participant, with the reason given: the
    analysis and the export follow it over the design's exclusion rules (`decisions.py`)."""

    __tablename__ = "decisions"

    participant_id: Mapped[int] = mapped_column(ForeignKey("participants.id"), primary_key=True)
    decision: Mapped[str] = mapped_column(String(8))  # include | exclude
    reason: Mapped[str] = mapped_column(Text)
    decided_at: Mapped[datetime] = mapped_column(default=utcnow)


class Preregistration(Base):
    """An experiment's preregistration lock (`perceptlab lock`): the design text, analysis plan
    and exclusion rules frozen under one SHA-256 (`planning/lock.py`). One per experiment."""

    __tablename__ = "preregistrations"

    id: Mapped[int] = mapped_column(primary_key=True)
    experiment_id: Mapped[int] = mapped_column(ForeignKey("experiments.id"), unique=True)
    sha256: Mapped[str] = mapped_column(String(64))
    version_number: Mapped[int] = mapped_column(Integer)
    design_text: Mapped[str] = mapped_column(Text)
    plan: Mapped[dict[str, Any]]  # the analysis call and the exclusion rules, as hashed
    locked_at: Mapped[datetime] = mapped_column(default=utcnow)


class Installation(Base):
    """One row: this installation's secret, shared by every worker and instance on the database.

    It salts the stored device hashes (so an address cannot be read back by hashing every
    address) and signs the dashboard's session cookies."""

    __tablename__ = "installation"

    id: Mapped[int] = mapped_column(primary_key=True)
    secret: Mapped[str] = mapped_column(String(64))


class StartLimit(Base):
    """A token bucket of session starts per client (a keyed hash of its address)."""

    __tablename__ = "start_limits"

    key: Mapped[str] = mapped_column(String(64), primary_key=True)
    tokens: Mapped[float] = mapped_column(Float)
    at: Mapped[float] = mapped_column(Float)  # seconds since the epoch of the last update


class Answer(Base):
    """One answer to a questionnaire item (`questions:`), as text (a number's digits)."""

    __tablename__ = "answers"
    __table_args__ = (UniqueConstraint("participant_id", "question"),)

    id: Mapped[int] = mapped_column(primary_key=True)
    participant_id: Mapped[int] = mapped_column(ForeignKey("participants.id"), index=True)
    question: Mapped[str] = mapped_column(String(64))
    value: Mapped[str] = mapped_column(Text)
    received_at: Mapped[datetime] = mapped_column(default=utcnow)


class Erasure(Base):
    """That a participant's rows were erased: when, from which study, why, and how many rows
    of each table. Nothing in it says who it was."""

    __tablename__ = "erasures"

    id: Mapped[int] = mapped_column(primary_key=True)
    experiment: Mapped[str] = mapped_column(String(64))
    reason: Mapped[str] = mapped_column(String(32))  # "withdrawn" | "request"
    rows: Mapped[dict[str, Any]]
    at: Mapped[datetime] = mapped_column(default=utcnow)


class Tombstone(Base):
    """That an identity withdrew from an experiment or was erased from it, so it cannot start it
    again: a keyed hash of the experiment and the identity (`tombstones.py`), nothing personal."""

    __tablename__ = "tombstones"

    key: Mapped[str] = mapped_column(String(64), primary_key=True)
    experiment: Mapped[str] = mapped_column(String(64))
    reason: Mapped[str] = mapped_column(String(32))  # as the Erasure's: "withdrawn" | "request"
    at: Mapped[datetime] = mapped_column(default=utcnow)


class RefusedDevice(Base):
    """A visit turned away because the design does not admit its device (no one's id in it)."""

    __tablename__ = "refused_devices"

    id: Mapped[int] = mapped_column(primary_key=True)
    experiment: Mapped[str] = mapped_column(String(64))
    device_class: Mapped[str] = mapped_column(String(16))
    reason: Mapped[str] = mapped_column(String(200))
    at: Mapped[datetime] = mapped_column(default=utcnow)
