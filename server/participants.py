"""Starting and resuming a participant's session."""

from __future__ import annotations

import secrets

from sqlalchemy import func, select
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session

from server.design import Design
from server.errors import not_found
from server.models import ExperimentVersion, Participant, Response, Trial
from server.registry import Served
from server.schedule import between_cells, schedule
from server.schemas import ParticipantPublic, TrialPublic


def find_participant(session: Session, token: str) -> Participant:
    participant = session.scalar(select(Participant).where(Participant.token == token))
    if participant is None:
        raise not_found("token", "no participant has this token")
    return participant


def start_or_resume(
    session: Session, served: Served, client_id: str, user_agent: str
) -> Participant:
    """The participant of `client_id` in this experiment (any version), created if new."""
    existing = session.scalar(
        select(Participant)
        .join(ExperimentVersion)
        .where(
            ExperimentVersion.experiment_id == _experiment_id(session, served),
            Participant.client_id == client_id,
        )
    )
    if existing is not None:
        return existing
    try:
        with session.begin_nested():
            return _create(session, served, client_id, user_agent)
    except IntegrityError:  # the same client started twice at once: keep the first
        return session.scalar(
            select(Participant).where(
                Participant.version_id == served.version_id, Participant.client_id == client_id
            )
        )


def _experiment_id(session: Session, served: Served) -> int:
    return session.get(ExperimentVersion, served.version_id).experiment_id


def _create(session: Session, served: Served, client_id: str, user_agent: str) -> Participant:
    design = served.design
    seed = secrets.randbelow(2**31)
    between = _least_filled_cell(session, served)
    participant = Participant(
        version_id=served.version_id,
        token=secrets.token_urlsafe(32),
        client_id=client_id,
        seed=seed,
        between=between,
        user_agent=user_agent[:512],
        completion_code=design.completion_code or secrets.token_hex(4).upper(),
    )
    session.add(participant)
    session.flush()
    session.add_all(
        Trial(
            participant_id=participant.id,
            index=planned.index,
            block=planned.block,
            stimulus=planned.stimulus,
            levels=planned.levels,
            practice=planned.practice,
        )
        for planned in schedule(design, seed, between)
    )
    session.flush()
    return participant


def _least_filled_cell(session: Session, served: Served) -> dict[str, str]:
    cells = between_cells(served.design)
    if len(cells) == 1:
        return cells[0]
    taken = session.scalars(
        select(Participant.between).where(Participant.version_id == served.version_id)
    ).all()
    counts = [sum(1 for between in taken if between == cell) for cell in cells]
    return cells[counts.index(min(counts))]


def answered_indices(session: Session, participant: Participant) -> list[int]:
    return list(
        session.scalars(
            select(Trial.index)
            .join(Response, Response.trial_id == Trial.id)
            .where(Trial.participant_id == participant.id)
            .order_by(Trial.index)
        )
    )


def trial_count(session: Session, participant: Participant) -> int:
    return session.scalar(select(func.count()).where(Trial.participant_id == participant.id))


def public_state(session: Session, participant: Participant, design: Design) -> ParticipantPublic:
    """What the participant's page needs to run or resume the session."""
    files = {stimulus.id: stimulus.file for stimulus in design.stimuli + design.practice.stimuli}
    trials = session.scalars(
        select(Trial).where(Trial.participant_id == participant.id).order_by(Trial.index)
    ).all()
    answered = answered_indices(session, participant)
    done = set(answered)
    return ParticipantPublic(
        token=participant.token,
        experiment=design.slug,
        version=participant.version.number,
        trials=[
            TrialPublic(
                index=trial.index,
                block=trial.block,
                practice=trial.practice,
                clip_url=f"/e/{design.slug}/clips/{files[trial.stimulus]}",
            )
            for trial in trials
        ],
        answered=answered,
        next_index=next((t.index for t in trials if t.index not in done), None),
        completed=participant.completed_at is not None,
        completion_code=participant.completion_code if participant.completed_at else None,
    )
