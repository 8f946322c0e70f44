"""A start's trial rows by `insert_rows` (COPY on PostgreSQL) are the rows SQLAlchemy's
INSERT writes: every column's stored text the same, JSON None as JSON null, text with quotes,
tabs, backslashes and newlines, on both databases."""

from __future__ import annotations

from perceptlab.server.store.bulk import insert_rows
from perceptlab.server.store.db import make_engine
from perceptlab.server.store.models import Experiment, ExperimentVersion, Participant, Trial
from sqlalchemy import String, cast, insert, select
from sqlalchemy.orm import Session


def trial_rows(participant_id: int) -> list[dict]:
    awkward = 'it\'s\ta \\ back\nslash, "quoted", é'
    return [
        {
            "participant_id": participant_id,
            "index": index,
            "block": index // 2,
            "stimulus": f"{awkward}{index}",
            "levels": {"profile": awkward, "ease": index / 3, "flag": index % 2 == 0},
            "practice": index == 0,
            "catch": index == 3,
            "alternatives": None if index % 2 else [{"file": awkward, "name": None}],
            "order": None if index % 2 else "ab",
        }
        for index in range(5)
    ]


def test_copied_rows_are_the_rows_sqlalchemy_inserts(database_url):
    engine = make_engine(database_url)
    with Session(engine) as session:
        experiment = Experiment(slug="bulk")
        session.add(experiment)
        session.flush()
        version = ExperimentVersion(
            experiment_id=experiment.id, number=1, sha256="0" * 64, title="t", text="x", design={}
        )
        session.add(version)
        session.flush()
        ids = []
        for token in ("a" * 43, "b" * 43):
            participant = Participant(
                version_id=version.id, token=token, client_id=token[:8], seed=1, between={}
            )
            session.add(participant)
            session.flush()
            ids.append(participant.id)
        session.execute(insert(Trial.__table__), trial_rows(ids[0]))
        insert_rows(session, Trial.__table__, trial_rows(ids[1]))
        session.commit()
        columns = [c for c in Trial.__table__.c if c.name not in ("id", "participant_id")]
        stored = {
            participant_id: session.execute(
                select(*(cast(c, String) for c in columns), *(c.is_(None) for c in columns))
                .where(Trial.participant_id == participant_id)
                .order_by(Trial.index)
            ).all()
            for participant_id in ids
        }
    engine.dispose()
    assert len(stored[ids[0]]) == 5
    assert stored[ids[0]] == stored[ids[1]]
