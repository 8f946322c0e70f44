"""A session start's statements: what it must know in one read, a new participant in one write.

The read (`look_up`) asks at once whether this identity already has a session of the experiment,
whether the experiment takes newcomers and whether the identity left it before (its tombstone).
The write (`insert_new`) bumps the experiment's start counter, inserts the participant's row
(with the experiment's first participant of the same browser) and its trials. On PostgreSQL it
is one statement, the counter's UPDATE and the participant's INSERT data-modifying CTEs whose
RETURNING feeds the next, the trials read from one JSON array: on an autocommit connection it is
its own transaction, atomic, and costs one round trip. Elsewhere (SQLite, in process) it is
three statements in the caller's transaction.

`participants.start_or_resume` runs them; on PostgreSQL a start of a design that counts no
places under the experiment's lock (one between cell, no quota, nothing adaptive) is those two
round trips and nothing else.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache
from typing import Any

from perceptlab.server.participation.recruiting import State
from perceptlab.server.store.models import (
    Experiment,
    ExperimentVersion,
    Participant,
    Tombstone,
    Trial,
)
from sqlalchemy import (
    JSON,
    Select,
    and_,
    bindparam,
    cast,
    column,
    func,
    insert,
    literal,
    or_,
    select,
    true,
    update,
)
from sqlalchemy.orm import Session

EXPERIMENTS, VERSIONS = Experiment.__table__, ExperimentVersion.__table__
PARTICIPANTS, TRIALS = Participant.__table__, Trial.__table__
# The trial columns a start writes (the adaptive ones, `procedure` and `x`, stay NULL).
TRIAL_COLUMNS = (
    "index",
    "block",
    "stimulus",
    "levels",
    "practice",
    "catch",
    "alternatives",
    "order",
)


@dataclass(frozen=True)
class Lookup:
    """What a start must know before it makes anyone."""

    existing: int | None  # the id of this identity's participant of the experiment, if any
    recruiting: State
    buried: bool  # the identity withdrew from the experiment or was erased from it


def look_up(session: Session, experiment_id: int, client_id: str, tombstone: str | None) -> Lookup:
    """One statement: this identity's participant of the experiment (any version), the
    experiment's recruiting state, and whether `tombstone` (a key, None for a pilot) is kept."""
    row = (
        session.connection()
        .execute(
            _look_up(), {"experiment_id": experiment_id, "client_id": client_id, "key": tombstone}
        )
        .one()
    )
    return Lookup(row.existing, row.recruiting, bool(row.buried))


def _taken() -> Select:
    """This identity's (`client_id`) participants of the experiment, any version."""
    return (
        select(PARTICIPANTS.c.id)
        .join(VERSIONS)
        .where(
            VERSIONS.c.experiment_id == bindparam("experiment_id"),
            PARTICIPANTS.c.client_id == bindparam("client_id"),
        )
    )


def _buried() -> Select:
    tombstones = Tombstone.__table__
    return select(tombstones.c.key).where(tombstones.c.key == bindparam("key"))


@cache
def _look_up() -> Select:
    recruiting = select(EXPERIMENTS.c.recruiting).where(
        EXPERIMENTS.c.id == bindparam("experiment_id")
    )
    return select(
        _taken().limit(1).scalar_subquery().label("existing"),  # an identity has one at most
        recruiting.scalar_subquery().label("recruiting"),
        _buried().exists().label("buried"),
    )


@dataclass(frozen=True)
class Guard:
    """A write made only if the start may make someone: the identity (the row's `client_id`)
    has no participant of the experiment, the experiment takes newcomers (a pilot's also while
    it is paused) and no tombstone is kept under `tombstone` (None: a pilot's, never looked
    for). What `look_up` reads, checked in the write itself: the start is then one statement."""

    pilot: bool
    tombstone: str | None


def insert_new(
    session: Session,
    experiment_id: int,
    row: dict[str, Any],
    trials: list[dict[str, Any]],
    guard: Guard | None = None,
) -> tuple[int, int | None] | None:
    """Bump the experiment's start counter and insert the participant `row` (every column but
    `id` and `same_browser_as`) and its `trials` (each `TRIAL_COLUMNS`): the participant's id and
    the experiment's earlier participant who started in the same browser (None if none).

    In the caller's transaction, or on PostgreSQL in autocommit as one transaction of its own.
    With a `guard` (PostgreSQL only) nothing is written, and None returned, unless it holds."""
    params = {**row, "experiment_id": experiment_id}
    connection = session.connection()  # Core statements: none of the ORM's work is needed
    if connection.dialect.name == "postgresql":
        params["trials"] = trials
        if guard is not None:
            params |= {"pilot": guard.pilot, "key": guard.tombstone}
        statement = _insert_new_postgresql(tuple(row), guard is not None)
        stored = connection.execute(statement, params).first()
        return None if stored is None else (stored.id, stored.same_browser_as)
    assert guard is None, "a guarded write is PostgreSQL's one statement"
    connection.execute(_bump(), params)
    stored = connection.execute(_insert_participant(tuple(row)), params).one()
    if trials:
        rows = [{"participant_id": stored.id, **trial} for trial in trials]
        connection.execute(insert(TRIALS), rows)
    return stored.id, stored.same_browser_as


def _bump():
    return (
        update(EXPERIMENTS)
        .where(EXPERIMENTS.c.id == bindparam("experiment_id"))
        .values(starts=EXPERIMENTS.c.starts + 1)
    )


def _first_of_browser():
    """The experiment's first participant who started in the browser `browser_id`."""
    return (
        select(func.min(PARTICIPANTS.c.id))
        .join(VERSIONS)
        .where(
            VERSIONS.c.experiment_id == bindparam("experiment_id"),
            PARTICIPANTS.c.browser_id == bindparam("browser_id"),
        )
        .scalar_subquery()
    )


def _participant_values(names: tuple[str, ...]) -> Select:
    columns = PARTICIPANTS.c
    return select(
        *(bindparam(name, type_=columns[name].type) for name in names), _first_of_browser()
    )


@cache
def _insert_participant(names: tuple[str, ...]):
    return (
        insert(PARTICIPANTS)
        .from_select([*names, "same_browser_as"], _participant_values(names))
        .returning(PARTICIPANTS.c.id, PARTICIPANTS.c.same_browser_as)
    )


def _guarded(bump):
    """The bump made only where `Guard` holds (no row: nothing more is written)."""
    recruiting = EXPERIMENTS.c.recruiting
    admitted = or_(recruiting == "open", and_(recruiting == "paused", bindparam("pilot")))
    return bump.where(admitted, ~_taken().exists(), ~_buried().exists())


@cache
def _insert_new_postgresql(names: tuple[str, ...], guarded: bool = False) -> Select:
    """PostgreSQL: the bump, the participant and its trials in one statement."""
    bump = _guarded(_bump()) if guarded else _bump()
    bumped = bump.returning(EXPERIMENTS.c.id).cte("bumped")
    values = _participant_values(names).select_from(bumped)
    made = (
        insert(PARTICIPANTS)
        .from_select([*names, "same_browser_as"], values)
        .returning(PARTICIPANTS.c.id, PARTICIPANTS.c.same_browser_as)
        .cte("made")
    )
    columns = TRIALS.c
    given = (
        func.json_to_recordset(bindparam("trials", type_=JSON))
        .table_valued(*(column(name, columns[name].type) for name in TRIAL_COLUMNS))
        .render_derived(name="given", with_types=True)
    )
    fields = [
        _stored_as_sqlalchemy_writes(given.c[name], columns[name].type) for name in TRIAL_COLUMNS
    ]
    trials = (
        insert(TRIALS)
        .from_select(
            ["participant_id", *TRIAL_COLUMNS],
            select(made.c.id, *fields).select_from(made.join(given, true())),
        )
        .cte("trials")
    )
    return select(made.c.id, made.c.same_browser_as).add_cte(bumped, made, trials)


def _stored_as_sqlalchemy_writes(field, kind):
    """A JSON column's None is stored as JSON null where SQLAlchemy writes it so (the row an ORM
    INSERT would store); json_to_recordset gives SQL NULL for it."""
    if isinstance(kind, JSON) and not kind.none_as_null:
        return func.coalesce(field, cast(literal("null"), JSON))
    return field
