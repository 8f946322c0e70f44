"""A known participant's answer in one statement: the INSERT that stores it only if its session,
its trial and its turn all match in the database, with the events the answer carries.

`responses.save_response` runs it for the participants this process knows; whatever it does not
store (a repeat, a trial not due, a completed session) goes through the checked path there,
which says why. An adaptive answer runs it inside its own transaction (`_save_adaptive`).
"""

from __future__ import annotations

from functools import cache

from perceptlab.server.participation.events import insert_events
from perceptlab.server.schemas import RECORDED, EventCreate
from perceptlab.server.store.models import Event, Participant, Response, Trial
from sqlalchemy import Connection, Insert, bindparam, func, select, union_all
from sqlalchemy.dialects import postgresql, sqlite

_EVENT_FIELDS = ("trial_index", "kind", "detail", "client_time")


def store_if_due(connection: Connection, params: dict, events: list[EventCreate]) -> bool:
    """Run the one-statement insert on `connection` (in autocommit); with the answer's events,
    in one transaction with them. True if the answer was stored."""
    statement = insert_if_due(connection.dialect.name)
    if not events:
        return connection.execute(statement, params).first() is not None
    if connection.dialect.name == "postgresql":  # still one statement, one round trip
        for number, event in enumerate(events):
            params |= {f"{name}_{number}": getattr(event, name) for name in _EVENT_FIELDS}
        return connection.execute(_insert_with_events(len(events)), params).first() is not None
    connection.execution_options(isolation_level=connection.default_isolation_level)
    with connection.begin():
        stored = connection.execute(statement, params).first()
        if stored is None:
            return False
        insert_events(connection, stored.participant_id, events, params["received_at"])
    return True


@cache
def _insert_with_events(count: int) -> Insert:
    """PostgreSQL: the one-statement insert (`insert_if_due`) and `count` events in one
    statement, the insert a data-modifying CTE whose RETURNING feeds the events' insert: the
    events are stored only if the answer is, and a row comes back only then."""
    stored = insert_if_due("postgresql").cte("stored")
    columns = Event.__table__.c
    rows = [
        select(
            stored.c.participant_id,
            *(bindparam(f"{name}_{number}", type_=columns[name].type) for name in _EVENT_FIELDS),
            bindparam("received_at", type_=columns.received_at.type),
        )
        for number in range(count)
    ]
    source = rows[0] if count == 1 else union_all(*rows)
    names = ["participant_id", *_EVENT_FIELDS, "received_at"]
    return postgresql.insert(Event).from_select(names, source).returning(Event.id)


@cache
def insert_if_due(dialect: str) -> Insert:
    """One statement: insert the response if the token's session is open, has this trial and
    this trial is due (the count of answered ones equals its index), else nothing."""
    insert = {"postgresql": postgresql.insert, "sqlite": sqlite.insert}[dialect]
    answered = (
        select(func.count())
        .select_from(Response)
        .where(Response.participant_id == Participant.id)
        .scalar_subquery()
    )
    names = ["trial_id", "participant_id", "idempotency_key", *RECORDED, "received_at"]
    values = select(
        Trial.id,
        Participant.id,
        bindparam("idempotency_key"),
        *(bindparam(name, type_=Response.__table__.c[name].type) for name in RECORDED),
        bindparam("received_at", type_=Response.__table__.c.received_at.type),
    ).where(
        Participant.token == bindparam("token"),
        Participant.completed_at.is_(None),
        Participant.withdrawn_at.is_(None),
        Trial.participant_id == Participant.id,
        Trial.index == bindparam("trial_index"),
        answered == bindparam("trial_index"),
    )
    return (
        insert(Response)
        .from_select(names, values)
        .on_conflict_do_nothing(index_elements=["trial_id"])
        .returning(Response.id, Response.participant_id)
    )
