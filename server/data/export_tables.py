"""The export's other tables: every scheduled trial, every participant, every event.

The responses table is `export.py`'s; these three complete it for a Psych-DS dataset
(`psychds.py`). Each table is a :class:`Table`: its columns with what each holds, said once,
and its rows; the CSV header and the dataset's ``variableMeasured`` are both made from it.
Names shared with the responses table (``participant``, ``trial``, a factor, a session column)
mean the same and are documented by `export.py`'s own entries.

The participants table is assembled from :data:`PARTICIPANT_SOURCES`, one per kind of fact
about a participant (the session, the between cell, the screen calibration, the device, the
panel's ids): a further kind, e.g. a questionnaire's answers, is one more source appended there.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import dataclass, field

from perceptlab.server.data.export import (
    LEADING,
    SESSION,
    column_docs,
    iso_utc,
    session_columns,
)
from perceptlab.server.data.export_choice import CHOICE, SHOWN, has_choice, shown_values
from perceptlab.server.design.schema import Design
from perceptlab.server.panels.protocols import listed_params
from perceptlab.server.review.decisions import decisions_of
from perceptlab.server.schemas import CalibrationCreate
from perceptlab.server.store.models import (
    Answer,
    Decision,
    Event,
    Experiment,
    ExperimentVersion,
    Participant,
    Response,
    Trial,
)
from sqlalchemy import select
from sqlalchemy.orm import Session

LEVEL_DOC = column_docs(["x"])["x"]  # "the trial's level of this factor", as the export says
PANEL_DOC = column_docs([], ["x"])["x"]


@dataclass
class Table:
    name: str  # the data file's description keyword: responses, trials, participants, events
    columns: dict[str, str]  # column -> what it holds, in order
    rows: list[dict] = field(default_factory=list)


@dataclass
class Context:
    """What the tables read: the experiment's designs (newest first), whether pilot sessions
    are in (as in the responses table: only when asked for) and the experimenter's decisions."""

    designs: list[Design]
    include_pilot: bool = False
    decisions: dict[int, Decision] = field(default_factory=dict)
    answers: dict[int, dict[str, str]] = field(default_factory=dict)  # participant -> item

    def names(self, pick: Callable[[Design], list[str]]) -> list[str]:
        out: list[str] = []
        for design in self.designs:
            out += [name for name in pick(design) if name not in out]
        return out


@dataclass(frozen=True)
class ParticipantSource:
    """Some columns of the participants table: their docs, and one participant's values."""

    columns: Callable[[Context], dict[str, str]]
    values: Callable[[Participant, list[str], Context], dict]


BETWEEN_DOC = "the participant's level of this between factor"


def _between_columns(context: Context) -> dict[str, str]:
    return {name: BETWEEN_DOC for name in context.names(lambda d: [f.name for f in d.between])}


def _calibration_columns(_context: Context) -> dict[str, str]:
    return {
        f"calibration_{name}": f"the screen calibration's {name.replace('_', ' ')} "
        "(empty without a calibration)"
        for name in CalibrationCreate.model_fields
    }


def _calibration_values(participant: Participant, columns: list[str], _ctx: Context) -> dict:
    measured = participant.calibration or {}
    return {name: measured.get(name.removeprefix("calibration_")) for name in columns}


def _question_columns(context: Context) -> dict[str, str]:
    texts = {}
    for design in context.designs:
        for question in design.questions:
            texts.setdefault(question.name, f"the answer to the question '{question.text}'")
    return texts


def _question_values(participant: Participant, columns: list[str], context: Context) -> dict:
    kinds = {q.name: q.type for d in context.designs for q in d.questions}
    given = context.answers.get(participant.id, {})
    out: dict = {}
    for name in columns:
        value = given.get(name)
        numeric = kinds.get(name) in ("number", "likert") and value not in (None, "")
        out[name] = int(value) if numeric else value  # stored as text; a number is a number
    return out


DEVICE = {
    "device_class": "desktop or touch, as the page found it (a design's `devices:` admits some)",
    "device": "a keyed hash of the participant's address and browser (the same device under "
    "two ids shares it)",
    "user_agent": "the browser's User-Agent at the start",
}
STARTED = {"started_at": "when the session started (server clock, UTC)"}

PARTICIPANT_SOURCES: list[ParticipantSource] = [
    ParticipantSource(
        lambda _c: {name: LEADING[name] for name in ("participant", "version", "client_id")},
        lambda p, _cols, _ctx: {
            "participant": p.id,
            "version": p.version.number,
            "client_id": p.client_id,
        },
    ),
    ParticipantSource(_between_columns, lambda p, cols, _ctx: {n: p.between.get(n) for n in cols}),
    ParticipantSource(
        lambda _c: {**STARTED, **SESSION},
        lambda p, _cols, ctx: {
            "started_at": iso_utc(p.started_at),
            **session_columns(p, ctx.decisions.get(p.id)),
        },
    ),
    ParticipantSource(_calibration_columns, _calibration_values),
    ParticipantSource(
        lambda _c: DEVICE,
        lambda p, _cols, _ctx: {
            "device_class": p.device_class,
            "device": p.device,
            "user_agent": p.user_agent,
        },
    ),
    ParticipantSource(
        lambda c: {name: PANEL_DOC for name in c.names(listed_params)},
        lambda p, cols, _ctx: {name: p.panel.get(name) for name in cols},
    ),
    ParticipantSource(_question_columns, _question_values),  # the questionnaire, last
]


def _experiment(
    session: Session, slug: str, include_pilot: bool = False
) -> tuple[Experiment, Context]:
    experiment = session.scalar(select(Experiment).where(Experiment.slug == slug))
    if experiment is None:
        raise ValueError(f"slug: no experiment '{slug}' in the database")
    designs = session.scalars(
        select(ExperimentVersion.design)
        .where(ExperimentVersion.experiment_id == experiment.id)
        .order_by(ExperimentVersion.number.desc())
    )
    context = Context([Design.model_validate(d) for d in designs], include_pilot)
    context.decisions = decisions_of(session, slug)
    answers = session.execute(
        select(Answer.participant_id, Answer.question, Answer.value)
        .join(Participant, Answer.participant_id == Participant.id)
        .join(ExperimentVersion, Participant.version_id == ExperimentVersion.id)
        .where(ExperimentVersion.experiment_id == experiment.id)
    )
    for participant_id, question, value in answers:
        context.answers.setdefault(participant_id, {})[question] = value
    return experiment, context


def _kept(query, context: Context):
    """The query without pilot sessions unless they were asked for (as the responses table)."""
    return query if context.include_pilot else query.where(Participant.pilot.is_(False))


def _participants(session: Session, experiment: Experiment, context: Context) -> list:
    query = (
        select(Participant)
        .join(ExperimentVersion)
        .where(ExperimentVersion.experiment_id == experiment.id)
        .order_by(Participant.id)
    )
    return list(session.scalars(_kept(query, context)))


def participants_table(session: Session, slug: str, include_pilot: bool = False) -> Table:
    experiment, context = _experiment(session, slug, include_pilot)
    parts = [(source, source.columns(context)) for source in PARTICIPANT_SOURCES]
    columns: dict[str, str] = {}
    for _source, docs in parts:
        columns.update({name: doc for name, doc in docs.items() if name not in columns})
    table = Table("participants", columns)
    for participant in _participants(session, experiment, context):
        row: dict = {}
        for source, docs in parts:
            row.update(source.values(participant, list(docs), context))
        table.rows.append({name: row.get(name) for name in columns})
    return table


TRIAL = {name: LEADING[name] for name in ("participant", "trial", "block", "practice")} | {
    "stimulus": LEADING["stimulus"],
    "catch": LEADING["catch"],
}
ANSWERED = {"answered": "true when the trial has a stored response (in the responses file)"}


def trials_table(session: Session, slug: str, include_pilot: bool = False) -> Table:
    """Every scheduled trial of every participant, answered or not, in schedule order (with
    the alternatives shown, for choice trials)."""
    experiment, context = _experiment(session, slug, include_pilot)
    choice = any(has_choice(design) for design in context.designs)
    shown = {name: CHOICE[name] for name in SHOWN} if choice else {}
    factors = [n for n in context.names(lambda d: [f.name for f in d.factors]) if n not in shown]
    table = Table("trials", {**TRIAL, **shown, **{n: LEVEL_DOC for n in factors}, **ANSWERED})
    query = (
        select(Trial, Response.id)
        .join(Participant, Trial.participant_id == Participant.id)
        .join(ExperimentVersion, Participant.version_id == ExperimentVersion.id)
        .outerjoin(Response, Response.trial_id == Trial.id)
        .where(ExperimentVersion.experiment_id == experiment.id)
        .order_by(Trial.participant_id, Trial.index)
    )
    for trial, response_id in session.execute(_kept(query, context)):
        table.rows.append(
            {
                "participant": trial.participant_id,
                "trial": trial.index,
                "block": trial.block,
                "practice": trial.practice,
                "stimulus": trial.stimulus,
                "catch": trial.catch,
                **(shown_values(trial) if choice else {}),
                **{name: trial.levels.get(name) for name in factors},
                "answered": response_id is not None,
            }
        )
    return table


EVENT = {
    "participant": LEADING["participant"],
    "trial": "the trial the event happened in (empty if none)",
    "kind": "what happened (e.g. focus_lost, visibility_hidden, clip_error)",
    "detail": "the event's details as the page sent them (JSON)",
    "client_time": "when it happened (browser clock, UTC)",
    "received_at": "when the server stored it (server clock, UTC)",
}


def events_table(session: Session, slug: str, include_pilot: bool = False) -> Table:
    experiment, context = _experiment(session, slug, include_pilot)
    table = Table("events", dict(EVENT))
    query = (
        select(Event)
        .join(Participant, Event.participant_id == Participant.id)
        .join(ExperimentVersion, Participant.version_id == ExperimentVersion.id)
        .where(ExperimentVersion.experiment_id == experiment.id)
        .order_by(Event.participant_id, Event.id)
    )
    for event in session.scalars(_kept(query, context)):
        table.rows.append(
            {
                "participant": event.participant_id,
                "trial": event.trial_index,
                "kind": event.kind,
                "detail": json.dumps(event.detail, sort_keys=True, ensure_ascii=False),
                "client_time": iso_utc(event.client_time),
                "received_at": iso_utc(event.received_at),
            }
        )
    return table
