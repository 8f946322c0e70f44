"""A participant's right to stop: withdrawing from the page, and erasing a person's rows.

- Withdrawing (`POST /api/participants/{token}/withdraw`) follows the design's `withdrawal:`:
  `delete` (the default) erases every row of the participant; `keep` keeps the answers given so
  far and marks the session withdrawn (it never completes, so no analysis counts it unless the
  experimenter says otherwise).
- `perceptlab delete SLUG --participant ID` erases one person's rows on request.

An erasure removes the participant's responses, events, questionnaire answers and trials and
the participant row itself (which holds the calibration, the panel's ids, the browser and the
device hash), and forgets it as another session's `same_browser_as`. What is logged
(:class:`Erasure`) says which study, when, why and how many rows: never who. A tombstone
(`tombstones.py`) keeps the identity from starting the study again; on SQLite the WAL is then
checkpointed, so the erased rows' old pages leave the disk.

An erasure first takes the participant row's write lock: the page's events, heartbeats and
answers still arriving either finish before it (and are erased with the rest) or wait for it and
then find nobody (a clean 404, `deps.py`), never a foreign key failing the withdrawal itself.
"""

from __future__ import annotations

import logging

from perceptlab.server.design.schema import Design
from perceptlab.server.panels.protocols import RETURN
from perceptlab.server.refusal import Refusal
from perceptlab.server.store.db import checkpoint
from perceptlab.server.store.models import (
    Base,
    Erasure,
    Experiment,
    ExperimentVersion,
    Participant,
    utcnow,
)
from perceptlab.server.trust.tombstones import bury
from sqlalchemy import delete, select, update
from sqlalchemy.orm import Session

log = logging.getLogger("perceptlab")


def _rows() -> list:
    """Every table with a participant_id (found, so a new table is never left behind),
    dependents first: responses before the trials they answer."""
    return [
        table
        for table in reversed(Base.metadata.sorted_tables)
        if "participant_id" in table.c and table.name != "participants"
    ]


def erase(session: Session, participant: Participant, reason: str) -> dict[str, int]:
    """Delete every row of `participant` and log the erasure; returns the rows per table.
    The caller commits."""
    slug = session.scalar(
        select(Experiment.slug)
        .join(ExperimentVersion)
        .where(ExperimentVersion.id == participant.version_id)
    )
    number = participant.id
    # The row's write lock (PostgreSQL; SQLite has one writer): a concurrent insert referring
    # to it commits before this or waits for it, so none is left to fail the delete below.
    session.execute(select(Participant.id).where(Participant.id == number).with_for_update())
    counts: dict[str, int] = {}
    for table in _rows():
        result = session.execute(delete(table).where(table.c.participant_id == number))
        counts[table.name] = result.rowcount
    session.execute(
        update(Participant)
        .where(Participant.same_browser_as == number)
        .values(same_browser_as=None)
    )
    counts["participants"] = session.execute(
        delete(Participant).where(Participant.id == number)
    ).rowcount
    session.add(Erasure(experiment=slug, reason=reason, rows=counts))
    bury(session, slug, participant, reason)
    log.info("erased one participant of %s (%s): %s", slug, reason, counts)
    return counts


def withdraw(session: Session, participant: Participant, design: Design) -> dict:
    """Stop the session for good, as the design's `withdrawal:` says; what the page tells the
    person (whether the answers were deleted, and the panel's way to return the task)."""
    if participant.completed_at is not None:
        raise Refusal("conflict", "token", "this session is completed; it cannot be withdrawn")
    if design.withdrawal == "delete":
        erase(session, participant, "withdrawn")
    elif participant.withdrawn_at is None:
        participant.withdrawn_at = utcnow()
    session.commit()
    if design.withdrawal == "delete":
        checkpoint(session)
    return {"deleted": design.withdrawal == "delete", "panel_return": design.recruitment in RETURN}


def find_to_erase(session: Session, slug: str, who: str) -> Participant:
    """The participant of experiment `slug` that `who` names: the export's participant number,
    or the id the browser or panel gave (`prolific:ID`, or just the panel's ID)."""
    experiment = session.scalar(select(Experiment.id).where(Experiment.slug == slug))
    if experiment is None:
        raise Refusal("not_found", "slug", f"no experiment '{slug}' in this database")
    query = select(Participant).join(ExperimentVersion)
    query = query.where(ExperimentVersion.experiment_id == experiment)
    if who.isdigit():
        found = session.scalar(query.where(Participant.id == int(who)))
    else:
        candidates = session.scalars(query.where(Participant.client_id.like(f"%{who}"))).all()
        matching = [p for p in candidates if p.client_id == who or p.client_id.endswith(f":{who}")]
        if len(matching) > 1:
            raise Refusal("conflict", "participant", f"'{who}' names several participants")
        found = matching[0] if matching else None
    if found is None:
        raise Refusal("not_found", "participant", f"no participant '{who}' in '{slug}'")
    return found
