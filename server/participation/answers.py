"""Questionnaire answers: checked against the design's items and stored all or nothing. They
are exported in the participants table (`export_tables.py`), one column per item."""

from __future__ import annotations

from perceptlab.server.design.schema import Design
from perceptlab.server.refusal import Refusal
from perceptlab.server.store.models import (
    Answer,
    Participant,
    utcnow,
)
from sqlalchemy import select
from sqlalchemy.orm import Session

Value = str | int | None


def save_answers(
    session: Session, participant: Participant, design: Design, sent: dict[str, Value]
) -> dict:
    """Store the answers to the items `sent` names (each checked; one wrong answer stores
    none). A repeat replaces an earlier answer while the session runs."""
    if participant.completed_at is not None or participant.withdrawn_at is not None:
        raise Refusal("conflict", "token", "this session has ended; it takes no more answers")
    items = {question.name: question for question in design.questions}
    unknown = sorted(set(sent) - set(items))
    if unknown:
        raise Refusal("invalid", f"answers.{unknown[0]}", f"no question '{unknown[0]}'")
    checked: dict[str, str] = {}
    for name, value in sent.items():
        try:
            checked[name] = items[name].check(value)
        except ValueError as error:
            raise Refusal("invalid", f"answers.{name}", f"{items[name].text}: {error}") from None
    stored = {
        answer.question: answer
        for answer in session.scalars(select(Answer).where(Answer.participant_id == participant.id))
    }
    for name, value in checked.items():
        if name in stored:
            stored[name].value, stored[name].received_at = value, utcnow()
        else:
            session.add(Answer(participant_id=participant.id, question=name, value=value))
    session.commit()
    return {"answered": sorted(set(stored) | set(checked))}


def answered(session: Session, participant: Participant) -> dict:
    names = session.scalars(select(Answer.question).where(Answer.participant_id == participant.id))
    return {"answered": sorted(names)}
