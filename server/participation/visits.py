"""What a person's visit to a study's page meets before anything is stored: a study that has
ended, one that is full, or a session they have already finished."""

from __future__ import annotations

from typing import Literal

from perceptlab.server.catalog.registry import Served
from perceptlab.server.design.schedule import between_cells
from perceptlab.server.panels.protocols import panel_params
from perceptlab.server.participation.assignment import cell_key, places
from perceptlab.server.participation.identity import panel_member
from perceptlab.server.store.models import Experiment, ExperimentVersion, Participant
from sqlalchemy import select
from sqlalchemy.orm import Session

Visit = Literal["new", "running", "finished", "full"]


def ever_served(session: Session, slug: str) -> bool:
    """Whether this slug was a study here (it is stored) even though it is no longer served."""
    return session.scalar(select(Experiment.id).where(Experiment.slug == slug)) is not None


def is_full(session: Session, served: Served) -> bool:
    """Whether every between cell has its quota taken (as `assign_cell` counts places): a
    start would be refused, so the page says so before the person reads the consent."""
    design = served.design
    quota = design.assignment.quota
    if quota is None:
        return False
    experiment_id = session.get(ExperimentVersion, served.version_id).experiment_id
    taken = places(session, design, experiment_id)
    return all(taken[cell_key(cell)] >= quota for cell in between_cells(design))


def visit_state(session: Session, served: Served, query: dict[str, str]) -> Visit:
    """What a visit to the page with this URL query meets.

    `finished`: the panel id in the link has completed the study (any version). `running`: it
    has a session going, which resumes even if the study filled up meanwhile. `full`: a new
    panel participant would be refused. A link design's participant is known only to their
    browser, so its page always loads (a full study is then said when the person agrees)."""
    design = served.design
    id_param, _ = panel_params(design)
    sent = query.get(id_param) if id_param else None
    panel_id = panel_member(design, sent) if sent else None
    if panel_id is None:
        return "new"
    experiment_id = session.get(ExperimentVersion, served.version_id).experiment_id
    found = session.execute(
        select(Participant.id, Participant.completed_at)
        .join(ExperimentVersion)
        .where(
            ExperimentVersion.experiment_id == experiment_id,
            Participant.client_id == f"{design.recruitment}:{panel_id}",
        )
    ).first()
    if found is not None:
        return "finished" if found.completed_at is not None else "running"
    return "full" if is_full(session, served) else "new"
