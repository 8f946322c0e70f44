"""A start's write (`start_statement.insert_new`: one statement on PostgreSQL) stores the rows
SQLAlchemy's ORM and INSERT store: every column's text the same, JSON None as JSON null, text
with quotes, tabs, backslashes and newlines, on both databases; and its read (`look_up`) finds
what the start must know."""

from __future__ import annotations

from datetime import UTC, datetime

from helpers.postgres import fresh_postgres
from perceptlab.server.participation.start_statement import (
    TRIAL_COLUMNS,
    Guard,
    insert_new,
    look_up,
)
from perceptlab.server.store.db import make_engine
from perceptlab.server.store.migrate import upgrade
from perceptlab.server.store.models import (
    Experiment,
    ExperimentVersion,
    Participant,
    Tombstone,
    Trial,
)
from sqlalchemy import String, cast, func, insert, select, update
from sqlalchemy.orm import Session

AWKWARD = 'it\'s\ta \\ back\nslash, "quoted", é'


def trials() -> list[dict]:
    return [
        {
            "index": index,
            "block": index // 2,
            "stimulus": f"{AWKWARD}{index}",
            "levels": {"profile": AWKWARD, "ease": index / 3, "flag": index % 2 == 0},
            "practice": index == 0,
            "catch": index == 3,
            "alternatives": None if index % 2 else [{"file": AWKWARD, "name": None}],
            "order": None if index % 2 else "ab",
        }
        for index in range(5)
    ]


def row(version_id: int, token: str) -> dict:
    return {
        "version_id": version_id,
        "token": token,
        "client_id": token[:8],
        "browser_id": "browser",
        "resume_hash": "f" * 64,
        "pilot": False,
        "seed": 7,
        "between": {"group": AWKWARD},
        "user_agent": AWKWARD,
        "panel": {"PROLIFIC_PID": "x"},
        "device": "d" * 32,
        "address": "a" * 32,
        "completion_code": "C0DE",
        "device_class": "desktop",
        "min_seconds": 12.5,
        "simulated": False,
        "started_at": datetime(2026, 12, 24, 10, 0, 0, 123456, tzinfo=UTC),
    }


def experiment_of(session: Session, slug: str, **columns) -> tuple[Experiment, ExperimentVersion]:
    """A stored experiment and its first version (flushed)."""
    experiment = Experiment(slug=slug, **columns)
    session.add(experiment)
    session.flush()
    version = ExperimentVersion(
        experiment_id=experiment.id, number=1, sha256=slug.ljust(64, "0"), title="t", text="x",
        design={},
    )  # fmt: skip
    session.add(version)
    session.flush()
    return experiment, version


def stored_text(session: Session, model, where) -> list[tuple]:
    columns = [c for c in model.__table__.c if c.name not in ("id", "participant_id", "token")]
    return session.execute(
        select(*(cast(c, String) for c in columns), *(c.is_(None) for c in columns)).where(where)
    ).all()


def test_the_start_write_stores_what_the_orm_stores(database_url):
    engine = make_engine(database_url)
    with Session(engine) as session:
        experiment, version = experiment_of(session, "start-write")
        # The ORM's way: the participant object flushed, the trials by an INSERT.
        orm = Participant(**row(version.id, "a" * 43), same_browser_as=None)
        session.add(orm)
        session.flush()
        rows = [{"participant_id": orm.id, **trial} for trial in trials()]
        session.execute(insert(Trial.__table__), rows)
        session.commit()
        starts = session.scalar(select(Experiment.starts).where(Experiment.id == experiment.id))
        made, same_browser = insert_new(session, experiment.id, row(version.id, "b" * 43), trials())
        session.commit()
        assert same_browser == orm.id  # the experiment's first participant in that browser
        assert session.get(Participant, made).same_browser_as == orm.id
        # The start counter bumped once.
        after = session.scalar(select(Experiment.starts).where(Experiment.id == experiment.id))
        assert after == starts + 1
        theirs = stored_text(session, Trial, Trial.participant_id == orm.id)
        ours = stored_text(session, Trial, Trial.participant_id == made)
        assert len(ours) == 5 and set(TRIAL_COLUMNS) < set(Trial.__table__.c.keys())
        assert ours == theirs
        people = [stored_columns(session, i) for i in (orm.id, made)]
    engine.dispose()
    # Every participant column alike, but those that tell them apart.
    differ = {name for name in people[0] if people[0][name] != people[1][name]}
    assert differ == {"id", "token", "client_id", "same_browser_as"}
    assert people[1]["started_at"] == people[0]["started_at"]


def stored_columns(session: Session, participant_id: int) -> dict[str, tuple]:
    columns = list(Participant.__table__.c)
    values = session.execute(
        select(*(cast(c, String) for c in columns), *(c.is_(None) for c in columns)).where(
            Participant.id == participant_id
        )
    ).one()
    return {c.name: (values[n], values[n + len(columns)]) for n, c in enumerate(columns)}


def test_the_start_read_finds_the_participant_the_state_and_the_tombstone(database_url):
    engine = make_engine(database_url)
    with Session(engine) as session:
        experiment, version = experiment_of(session, "start-read", recruiting="paused")
        session.add(Tombstone(key="k" * 64, experiment="start-read", reason="withdrawn"))
        session.flush()
        participant = Participant(**row(version.id, "c" * 43))
        session.add(participant)
        session.commit()
        found = look_up(session, experiment.id, participant.client_id, "k" * 64)
        assert (found.existing, found.recruiting, found.buried) == (participant.id, "paused", True)
        nobody = look_up(session, experiment.id, "someone else", None)
        assert (nobody.existing, nobody.recruiting, nobody.buried) == (None, "paused", False)
    engine.dispose()


def test_a_guarded_write_makes_someone_only_where_the_start_may(postgres_server):
    """PostgreSQL's one-statement start (`Guard`): nothing is written for an identity that
    has a participant, while the study is paused (but for a pilot), or for a tombstone."""
    url, drop = fresh_postgres(postgres_server)
    upgrade(url)
    engine = make_engine(url)
    with Session(engine) as session:
        experiment, version = experiment_of(session, "start-guard")
        session.add(Tombstone(key="t" * 64, experiment="start-guard", reason="withdrawn"))
        session.commit()

        def write(token: str, guard: Guard):
            made = insert_new(session, experiment.id, row(version.id, token), trials(), guard)
            session.commit()
            return made

        def count() -> int:
            return session.scalar(select(func.count()).select_from(Participant))

        first = write("d" * 43, Guard(pilot=False, tombstone=None))
        assert first is not None and count() == 1
        assert write("d" * 8 + "e" * 35, Guard(pilot=False, tombstone=None)) is None  # taken
        assert write("f" * 43, Guard(pilot=False, tombstone="t" * 64)) is None  # buried
        session.execute(update(Experiment).values(recruiting="paused"))
        session.commit()
        assert write("g" * 43, Guard(pilot=False, tombstone=None)) is None  # paused
        assert write("h" * 43, Guard(pilot=True, tombstone=None)) is not None  # a pilot may
        session.execute(update(Experiment).values(recruiting="closed"))
        session.commit()
        assert write("i" * 43, Guard(pilot=True, tombstone=None)) is None  # closed to all
        assert count() == 2
        trial_rows = session.scalar(select(func.count()).select_from(Trial))
        assert trial_rows == 2 * len(trials())  # none for a write held back
        starts = session.scalar(select(Experiment.starts).where(Experiment.id == experiment.id))
        assert starts == 2  # the counter bumped only for those made
    engine.dispose()
    drop()
