"""What a participant's page is told of its session: its trials and clips, what is answered,
and whether it is complete (`public_state`)."""

from __future__ import annotations

from collections.abc import Sequence

from perceptlab.server.catalog.clips import MISSING
from perceptlab.server.catalog.pins import VersionedClips
from perceptlab.server.design.schedule import PlannedTrial, clip_files
from perceptlab.server.design.schema import Design
from perceptlab.server.schemas import ParticipantPublic, TrialPublic
from perceptlab.server.store.models import Participant, Response, Trial
from perceptlab.server.trust.quality import withheld
from sqlalchemy import func, select
from sqlalchemy.orm import Session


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


def public_state(
    session: Session,
    participant: Participant,
    design: Design,
    clips: VersionedClips | None,
    clip_base: str | None = None,
    resume_secret: str | None = None,
    new_trials: Sequence[PlannedTrial] | None = None,
    served_number: int | None = None,
) -> ParticipantPublic:
    """What the participant's page needs to run or resume the session.

    `new_trials` are the trials of a participant who has just started (`start_or_resume`
    gives them): nothing answered yet, nothing to read back from the database.
    `served_number`, for a participant of the version being served, is that version's number:
    its row is not read either (its clips are named by the pins this process keeps of it).

    Clips come from the app (`/e/{slug}/clips/NAME`) unless `clip_base` names another place
    (`BASE/{slug}/NAME`, as `perceptlab clips publish` writes them); NAME is the clip's content
    hash (`clips.py`), never its file name. `clips` is None when the experiment is no longer
    served (its clips are then not either). A choice trial (fixed pair or adaptive) gives both
    clips in the order shown (`clip_urls`); an adaptive clip not rendered yet is named
    MISSING (the route waits for it before it answers).
    """
    base = f"{clip_base.rstrip('/')}/{design.slug}" if clip_base else f"/e/{design.slug}/clips"
    files = {stimulus.id: stimulus.file for stimulus in design.every_stimulus}
    if new_trials is None:
        trials: Sequence[Trial] | Sequence[PlannedTrial] = session.scalars(
            select(Trial).where(Trial.participant_id == participant.id).order_by(Trial.index)
        ).all()
        answered = answered_indices(session, participant)
    else:
        trials, answered = new_trials, []
    shown = {trial.index: clip_files(trial, files) for trial in trials}
    used = {file for played in shown.values() for file in played}
    # Named by the participant's own version's pins: the bytes they started with (`pins.py`).
    version = participant.version_id if served_number is not None else participant.version
    names = {file: clips.name(file, version) if clips else MISSING for file in used}
    done = set(answered)
    return ParticipantPublic(
        token=participant.token,
        experiment=design.slug,
        version=served_number if served_number is not None else participant.version.number,
        trials=[
            TrialPublic(
                index=trial.index,
                block=trial.block,
                practice=trial.practice,
                clip_url=f"{base}/{names[shown[trial.index][0]]}",
                clip_urls=(
                    None
                    if trial.alternatives is None
                    else [f"{base}/{names[file]}" for file in shown[trial.index]]
                ),
            )
            for trial in trials
        ],
        answered=answered,
        next_index=next((t.index for t in trials if t.index not in done), None),
        completed=participant.completed_at is not None,
        completion_code=(
            participant.completion_code
            if participant.completed_at and not withheld(session, participant)
            else None
        ),
        calibration=participant.calibration,
        resume_secret=resume_secret,
    )
