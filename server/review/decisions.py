"""The experimenter's decision on one participant: include or exclude, with a reason.

A decision is stored apart from the data (nothing is deleted) and overrides the design's
exclusion rules in the analysis (`exclusions.py`): *exclude* leaves the participant out whatever
the rules say, *include* keeps them whatever the rules say (a pilot stays out unless pilots are
asked for). The export carries it in its `decision` and `decision_reason` columns. A new
decision replaces the last; *clear* removes it, and the rules decide again.
"""

from __future__ import annotations

from typing import Literal

from perceptlab.server.store.models import (
    Decision,
    Experiment,
    ExperimentVersion,
    Participant,
)
from sqlalchemy import delete, select
from sqlalchemy.orm import Session

Verdict = Literal["include", "exclude"]
VERDICTS = ("include", "exclude", "clear")
MAX_REASON = 500


def decide(session: Session, slug: str, participant_id: int, decision: str, reason: str) -> None:
    """Store (or, with `clear`, remove) the decision on participant `participant_id` of `slug`."""
    if decision not in VERDICTS:
        raise ValueError(f"decision: '{decision}' is not one of {', '.join(VERDICTS)}")
    reason = " ".join(reason.split())
    if decision != "clear" and not reason:
        raise ValueError("reason: say why (it is stored with the decision and reported)")
    if len(reason) > MAX_REASON:
        raise ValueError(f"reason: at most {MAX_REASON} characters")
    found = session.scalar(
        select(Participant.id)
        .join(ExperimentVersion)
        .join(Experiment)
        .where(Experiment.slug == slug, Participant.id == participant_id)
    )
    if found is None:
        raise ValueError(f"participant: experiment '{slug}' has no participant {participant_id}")
    session.execute(delete(Decision).where(Decision.participant_id == participant_id))
    if decision != "clear":
        session.add(Decision(participant_id=participant_id, decision=decision, reason=reason))
    session.flush()


def decisions_of(session: Session, slug: str) -> dict[int, Decision]:
    """Participant number -> the experimenter's decision, for experiment `slug`."""
    query = (
        select(Decision)
        .join(Participant, Decision.participant_id == Participant.id)
        .join(ExperimentVersion)
        .join(Experiment)
        .where(Experiment.slug == slug)
    )
    return {decision.participant_id: decision for decision in session.scalars(query)}
