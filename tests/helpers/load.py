"""What simulated participants (perceptlab.server.planning.bots) were acknowledged, checked
against what the database stored: for the load tests with faults (one server, SIGKILLed) and
with two instances behind nginx."""

from __future__ import annotations

from perceptlab.server.store.models import Participant, Response, Trial
from sqlalchemy import select, text
from sqlalchemy.engine import Engine


def stored_count(engine: Engine) -> int:
    with engine.connect() as connection:
        return connection.scalar(text("select count(*) from responses")) or 0


def check_database(engine: Engine, records: list[dict]) -> tuple[int, int]:
    """(lost, duplicated): acknowledged responses missing or different, trials with 2+ rows."""
    rows: dict[tuple[str, int], list[tuple[float, str]]] = {}
    query = (
        select(Participant.token, Trial.index, Response.value, Response.idempotency_key)
        .join(Trial, Trial.id == Response.trial_id)
        .join(Participant, Participant.id == Trial.participant_id)
    )
    with engine.connect() as connection:
        for token, index, value, key in connection.execute(query):
            rows.setdefault((token, index), []).append((value, key))
    lost = sum(
        1
        for record in records
        if rows.get((record["token"], record["trial_index"]))
        != [(record["value"], record["idempotency_key"])]
    )
    duplicated = sum(len(stored) - 1 for stored in rows.values())
    return lost, duplicated
