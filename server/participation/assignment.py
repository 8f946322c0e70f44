"""Places in between cells: balance and quotas, counted from sessions that can still finish.

A session holds a place in its between cell once completed, or while it can still finish:
started less than `assignment.session_timeout_minutes` ago *and* active (started, answered or
sent an event) less than `assignment.idle_minutes` ago. Pilot sessions never hold one, and on
a panel design every other session carries a panel id (`identity.py`). So starts that go quiet
give their places back after `idle_minutes`, and a burst of starts cannot close a study for the
whole timeout.

A quota caps completions: new sessions go only to cells with a free place, and a session whose
cell filled up while it was idle cannot complete (it is told the panel's way to give the place
back). Assignment and completion take the experiment row's write lock first, which serialises
them on SQLite and PostgreSQL alike, so simultaneous starts or completions never over-fill a cell.
A session the design's quality rules held back from its code (`quality.py`) takes no place until
the experimenter includes it.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Iterable
from datetime import datetime, timedelta
from typing import Literal

from perceptlab.server.design.schedule import between_cells
from perceptlab.server.design.schema import Design
from perceptlab.server.panels.protocols import full_message
from perceptlab.server.refusal import Refusal
from perceptlab.server.store.models import (
    Event,
    Experiment,
    ExperimentVersion,
    Participant,
    Response,
    utcnow,
)
from perceptlab.server.trust.quality import holds_a_place
from sqlalchemy import Select, func, or_, select, update
from sqlalchemy.orm import Session

Status = Literal["completed", "in_progress", "dropped"]


def lock_experiment(session: Session, experiment_id: int) -> None:
    """Take the experiment row's write lock, held until the commit."""
    session.execute(
        update(Experiment).where(Experiment.id == experiment_id).values(starts=Experiment.starts)
    )


def counts_places(design: Design) -> bool:
    """Whether a start must count the places taken (under the experiment's lock) to assign
    its cell: several between cells to balance, or a quota to keep."""
    return design.assignment.quota is not None or len(between_cells(design)) > 1


def last_activity(session: Session, ids: Select | Iterable[int]) -> dict[int, datetime]:
    """The time of each participant's latest response or event (those with neither are absent)."""
    ids = ids if isinstance(ids, Select) else list(ids)
    latest: dict[int, datetime] = {}
    for model in (Response, Event):
        rows = session.execute(
            select(model.participant_id, func.max(model.received_at))
            .where(model.participant_id.in_(ids))
            .group_by(model.participant_id)
        )
        for participant_id, moment in rows:
            if moment is not None:
                latest[participant_id] = max(moment, latest.get(participant_id, moment))
    return latest


def status(
    design: Design,
    started_at: datetime,
    completed_at: datetime | None,
    active_at: datetime | None,
    now: datetime,
) -> Status:
    """Completed, in progress (it can still finish) or dropped out."""
    if completed_at is not None:
        return "completed"
    rules = design.assignment
    active = max(started_at, active_at or started_at)
    recent = now - active < timedelta(minutes=rules.idle_minutes)
    if recent and now - started_at < timedelta(minutes=rules.session_timeout_minutes):
        return "in_progress"
    return "dropped"


def places(session: Session, design: Design, experiment_id: int) -> Counter[tuple]:
    """How many places each between cell has taken (completed or able to finish)."""
    now = utcnow()
    cutoff = now - timedelta(minutes=design.assignment.session_timeout_minutes)
    rows = session.execute(
        select(
            Participant.id, Participant.between, Participant.started_at, Participant.completed_at
        )
        .join(ExperimentVersion)
        .where(
            ExperimentVersion.experiment_id == experiment_id,
            Participant.pilot.is_(False),
            or_(Participant.completed_at.is_not(None), Participant.started_at >= cutoff),
            holds_a_place(),
        )
    ).all()
    active = last_activity(session, [row.id for row in rows if row.completed_at is None])
    return Counter(
        cell_key(row.between)
        for row in rows
        if status(design, row.started_at, row.completed_at, active.get(row.id), now) != "dropped"
    )


def cell_key(between: dict[str, str]) -> tuple:
    return tuple(sorted(between.items()))


def assign_cell(
    session: Session, design: Design, experiment_id: int, *, pilot: bool = False
) -> dict[str, str]:
    """The least-filled cell with a free place (call with the experiment's lock held).

    A pilot goes to the least-filled cell even when the study is full: it takes no place.
    """
    cells = between_cells(design)
    if not counts_places(design):
        return cells[0]
    taken = places(session, design, experiment_id)
    counts = [taken[cell_key(cell)] for cell in cells]
    quota = design.assignment.quota
    open_cells = [i for i, n in enumerate(counts) if pilot or quota is None or n < quota]
    if not open_cells:
        raise Refusal("closed", "slug", full_message(design))
    return cells[min(open_cells, key=lambda i: counts[i])]


def check_quota_at_completion(
    session: Session, participant: Participant, design: Design, experiment_id: int
) -> None:
    """Refuse to complete a session whose cell already has its quota of completed sessions
    (call with the experiment's lock held)."""
    quota = design.assignment.quota
    if quota is None or participant.pilot:
        return
    completed = session.scalars(
        select(Participant.between)
        .join(ExperimentVersion)
        .where(
            ExperimentVersion.experiment_id == experiment_id,
            Participant.pilot.is_(False),
            Participant.completed_at.is_not(None),
            Participant.id != participant.id,
            holds_a_place(),
        )
    ).all()
    mine = cell_key(participant.between)
    if sum(1 for between in completed if cell_key(between) == mine) >= quota:
        raise Refusal("closed", "token", full_message(design, late=True))
