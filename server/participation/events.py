"""An event of a participant this process knows, stored in one statement.

The page sends an event per trial (`played`, when the clip has played to its end) beside the
answer. A token whose event this process has stored once is kept with its participant's id
(which never changes), so the next ones need no lookup and no Session: the route stores them
with one INSERT while the process's lease of the token's events limit has calls left
(`token_limits.TokenLimits.spend`); the others take the checked path (`AsParticipant`).
"""

from __future__ import annotations

from datetime import datetime

from perceptlab.server.refusal import Refusal
from perceptlab.server.schemas import EventCreate
from perceptlab.server.store.models import Event, utcnow
from sqlalchemy import Connection, insert
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session

_KNOWN_MAX = 100_000  # emptied when full (a miss costs one checked event)
_ids: dict[str, int] = {}  # token -> participant id
_INSERT = insert(Event.__table__)


def event_row(participant_id: int, sent: EventCreate, received_at: datetime) -> dict:
    """The `events` row of an event a participant sent."""
    return {
        "participant_id": participant_id,
        "trial_index": sent.trial_index,
        "kind": sent.kind,
        "detail": sent.detail,
        "client_time": sent.client_time,
        "received_at": received_at,
    }


def insert_events(
    connection: Connection | Session,
    participant_id: int,
    events: list[EventCreate],
    received_at: datetime,
) -> None:
    """Store the events an answer carried, in the caller's transaction."""
    connection.execute(_INSERT, [event_row(participant_id, sent, received_at) for sent in events])


def remember_participant(token: str, participant_id: int) -> None:
    if len(_ids) >= _KNOWN_MAX:
        _ids.clear()
    _ids[token] = participant_id


def known_participant_id(token: str) -> int | None:
    """The participant id of a token this process has stored an event of, or None."""
    return _ids.get(token)


def insert_event(
    connection: Connection, token: str, participant_id: int, sent: EventCreate
) -> None:
    """Store an event of a known participant in one statement (`connection` in autocommit).
    A participant erased since is refused as an unknown token is: the foreign key refuses the
    row."""
    try:
        connection.execute(_INSERT, event_row(participant_id, sent, utcnow()))
    except IntegrityError:
        _ids.pop(token, None)
        raise Refusal("not_found", "token", "no participant has this token") from None
