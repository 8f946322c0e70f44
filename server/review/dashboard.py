"""The experimenter's view of each experiment: versions, progress per between cell, times."""

from __future__ import annotations

import statistics
from dataclasses import dataclass, field

from perceptlab.server.catalog.registry import Registry
from perceptlab.server.data.codes import completion_codes
from perceptlab.server.design.schedule import between_cells
from perceptlab.server.participation.assignment import cell_key, last_activity, status
from perceptlab.server.planning.lock import status as lock_status
from perceptlab.server.review.exclusions import screened_data
from perceptlab.server.review.quality import wanted
from perceptlab.server.store.models import (
    Event,
    Experiment,
    ExperimentVersion,
    Participant,
    Response,
    utcnow,
)
from sqlalchemy import func, select
from sqlalchemy.orm import Session


@dataclass
class CellProgress:
    between: dict[str, str]
    completed: int = 0
    in_progress: int = 0
    dropped: int = 0
    quota: int | None = None


@dataclass
class ExperimentSummary:
    slug: str
    title: str
    target: int | None  # completions wanted (`quality.wanted`); None: no number
    versions: list[dict] = field(default_factory=list)
    cells: list[CellProgress] = field(default_factory=list)
    started: int = 0
    completed: int = 0
    dropped: int = 0
    responses: int = 0
    focus_events: int = 0
    median_minutes: float | None = None
    excluded: list[dict] = field(default_factory=list)  # {"participant", "reason"}
    pilots: int = 0
    recruiting: str = "open"  # open | paused | closed (recruiting.py)
    pilot_url: str = ""
    codes: list[dict] = field(default_factory=list)  # the completed sessions (codes.py)
    code_columns: list[str] = field(default_factory=list)
    simulated: int = 0  # bot sessions (`perceptlab simulate`): not in the median time
    preregistration: dict = field(default_factory=dict)  # lock.status: hash, matches, message


def summaries(session: Session, registry: Registry) -> list[ExperimentSummary]:
    return [summary(session, registry, slug) for slug in registry.slugs()]


def summary(session: Session, registry: Registry, slug: str) -> ExperimentSummary:
    design = registry.get(slug).design
    result = ExperimentSummary(slug, design.title, wanted(design))
    experiment = session.scalar(select(Experiment).where(Experiment.slug == slug))
    participants = session.scalars(
        select(Participant)
        .join(ExperimentVersion)
        .where(ExperimentVersion.experiment_id == experiment.id)
    ).all()
    result.versions = _versions(session, experiment.id)
    cells = {
        cell_key(c): CellProgress(c, quota=design.assignment.quota) for c in between_cells(design)
    }
    durations = []
    now = utcnow()
    active = last_activity(session, [p.id for p in participants if p.completed_at is None])
    for participant in participants:
        if participant.pilot:  # a try-out: in no cell's figures
            result.pilots += 1
            continue
        cell = cells.setdefault(cell_key(participant.between), CellProgress(participant.between))
        state = status(
            design,
            participant.started_at,
            participant.completed_at,
            active.get(participant.id),
            now,
        )
        if state == "completed":
            cell.completed += 1
            if not participant.simulated:  # a bot's time says nothing about people's
                durations.append(
                    (participant.completed_at - participant.started_at).total_seconds()
                )
        elif state == "in_progress":
            cell.in_progress += 1
        else:
            cell.dropped += 1
    result.cells = list(cells.values())
    result.started = len(participants) - result.pilots  # pilots are counted apart
    result.completed = sum(c.completed for c in result.cells)
    result.dropped = sum(c.dropped for c in result.cells)
    ids = [p.id for p in participants]
    result.responses = _count(session, Response, ids)
    result.focus_events = _count(
        session, Event, ids, Event.kind.in_(["focus_lost", "visibility_hidden"])
    )
    if durations:
        result.median_minutes = round(statistics.median(durations) / 60, 1)
    if design.analysis is not None:
        result.excluded = screened_data(session, slug).excluded
    result.code_columns, result.codes = completion_codes(session, slug)
    result.recruiting = experiment.recruiting
    result.pilot_url = pilot_url(slug)
    result.simulated = sum(1 for p in participants if p.simulated)
    result.preregistration = lock_status(session, slug)
    return result


def pilot_url(slug: str, base: str = "") -> str:
    """The link of a pilot session: the participant page with `?pilot` (`identity.py`)."""
    return f"{base.rstrip('/')}/e/{slug}?pilot=1"


def _versions(session: Session, experiment_id: int) -> list[dict]:
    rows = session.execute(
        select(ExperimentVersion.number, ExperimentVersion.created_at, func.count(Participant.id))
        .outerjoin(Participant, Participant.version_id == ExperimentVersion.id)
        .where(ExperimentVersion.experiment_id == experiment_id)
        .group_by(ExperimentVersion.id)
        .order_by(ExperimentVersion.number)
    )
    return [{"number": n, "created_at": c, "participants": k} for n, c, k in rows]


def _count(session: Session, model, participant_ids: list[int], *where) -> int:
    if not participant_ids:
        return 0
    query = (
        select(func.count())
        .select_from(model)
        .where(model.participant_id.in_(participant_ids), *where)
    )
    return session.scalar(query)
