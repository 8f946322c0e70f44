"""Which completed sessions are held back from their completion code (`quality:` in the design,
`perceptlab.server.design.quality`), and why.

A held session is completed and kept like any other; only its code and the panel's redirect are
withheld, so a script that answers in no time, always the same, or without watching is paid
nothing automatically. The reason is decided once, at the completion, and stored with it
(`Participant.held_reason`); until the session is released it takes no place in a quota. The
reasons name the rule and the session's own figures, never a cell's property: they are for the
experimenter (`perceptlab codes`, the dashboard, the participants listing), and the participant
is told only that the session is kept for review. An *include* decision (`review/decisions.py`)
releases the code.

A bot accepted on a panel design (only where the server allows simulated participants) does
not wait for its clips, so the playing-time rule does not judge it; the answer rules do.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

from perceptlab.server.design.quality import Quality
from perceptlab.server.design.schema import Design
from perceptlab.server.review.decisions import decisions_of
from perceptlab.server.store.models import (
    Decision,
    Experiment,
    ExperimentVersion,
    Participant,
    Response,
    Trial,
    utcnow,
)
from sqlalchemy import ColumnElement, or_, select
from sqlalchemy.orm import Session

_CHUNK = 500  # participants per query: under every database's limit of bound parameters

# Below this share of the clips' playing time a session was not played through; the margin
# covers the clock's granularity and frames dropped at the end of a clip.
MIN_FRACTION = 0.9


@dataclass(frozen=True)
class Answer:
    """One stored answer, as the rules see it."""

    stimulus: str
    practice: bool
    catch: bool
    value: float
    rt_ms: float


def clock_exempt(participant: Participant, design: Design) -> bool:
    """A simulated session on a panel design: admitted only by a server that allows them
    (`perceptlab.server.trust.simulated`), and it does not play its clips."""
    return participant.simulated and design.recruitment != "link"


def seconds_needed(participant: Participant, trials: int, rules: Quality | None) -> float:
    """The least time on the server's clock a session of `trials` answers plausibly takes."""
    clips = MIN_FRACTION * (participant.min_seconds or 0.0)
    per_answer = rules.min_response_ms if rules is not None else None
    return clips + trials * (per_answer or 0.0) / 1000


def elapsed_seconds(participant: Participant) -> float:
    end = participant.completed_at or utcnow()
    return (end - participant.started_at).total_seconds()


def too_fast(participant: Participant) -> bool:
    """Whether the completed (or, if not, the running) session is shorter than its clips."""
    if not participant.min_seconds:
        return False
    return elapsed_seconds(participant) < seconds_needed(participant, 0, None)


def held_reasons(participant: Participant, design: Design, answers: list[Answer]) -> list[str]:
    """The `quality:` rules this session breaks (none without the block)."""
    rules = design.quality
    if rules is None:
        return []
    reasons = []
    if rules.min_response_ms is not None and not clock_exempt(participant, design):
        needed = seconds_needed(participant, len(answers), rules)
        elapsed = elapsed_seconds(participant)
        if elapsed < needed:
            reasons.append(
                f"finished in {elapsed:.0f} s, less than its clips and "
                f"{rules.min_response_ms:.0f} ms per answer take ({needed:.0f} s)"
            )
    main = [answer for answer in answers if not answer.practice and not answer.catch]
    if (
        rules.straight_lining is not None
        and len(main) >= rules.straight_lining
        and len({answer.value for answer in main}) == 1
    ):
        reasons.append(f"the same answer on all {len(main)} trials")
    fast = sum(1 for answer in main if answer.rt_ms < rules.fast_rt_ms)
    if rules.max_fast_share is not None and main and fast > rules.max_fast_share * len(main):
        reasons.append(f"{fast} of {len(main)} answers faster than {rules.fast_rt_ms:.0f} ms")
    failed = _failed_catch(design, answers)
    if rules.max_failed_catch is not None and failed > rules.max_failed_catch:
        reasons.append(f"failed {failed} catch trial(s)")
    return reasons


def _failed_catch(design: Design, answers: list[Answer]) -> int:
    catches = {catch.id: catch for catch in design.catch_trials}
    return sum(
        1
        for answer in answers
        if answer.catch
        and answer.stimulus in catches
        and abs(answer.value - catches[answer.stimulus].answer) > catches[answer.stimulus].tolerance
    )


def answers_of(session: Session, participant_ids: Iterable[int]) -> dict[int, list[Answer]]:
    """Participant -> their stored answers, in a query per `_CHUNK` of them."""
    ids = list(participant_ids)
    found: dict[int, list[Answer]] = {number: [] for number in ids}
    for start in range(0, len(ids), _CHUNK):
        rows = session.execute(
            select(
                Trial.participant_id,
                Trial.stimulus,
                Trial.practice,
                Trial.catch,
                Response.value,
                Response.rt_ms,
            )
            .join(Response, Response.trial_id == Trial.id)
            .where(Trial.participant_id.in_(ids[start : start + _CHUNK]))
            .order_by(Trial.participant_id, Trial.index)
        )
        for number, stimulus, practice, catch, value, rt_ms in rows:
            found[number].append(Answer(stimulus, practice, catch, value, rt_ms))
    return found


@dataclass(frozen=True)
class Held:
    """Why a completed session's code is held back, and whether the experimenter released it."""

    reason: str
    approved: bool


def held_back(session: Session, slug: str) -> dict[int, Held]:
    """Participant -> why, for every session of experiment `slug` whose code was held back
    (released ones too, marked `approved`)."""
    held = session.execute(
        select(Participant.id, Participant.held_reason)
        .join(ExperimentVersion, Participant.version_id == ExperimentVersion.id)
        .join(Experiment, ExperimentVersion.experiment_id == Experiment.id)
        .where(Experiment.slug == slug, Participant.held_reason.is_not(None))
    ).all()
    if not held:
        return {}
    decisions = decisions_of(session, slug)
    return {
        number: Held(reason, number in decisions and decisions[number].decision == "include")
        for number, reason in held
    }


def holds_a_place() -> ColumnElement[bool]:
    """SQL: the session's code was not held back, or the experimenter has released it."""
    released = select(Decision.participant_id).where(Decision.decision == "include")
    return or_(Participant.held_reason.is_(None), Participant.id.in_(released))


def withheld(session: Session, participant: Participant) -> bool:
    """Whether this session's code is held back: its rules held it, the experimenter has not
    included it."""
    if participant.held_reason is None:
        return False
    decision = session.get(Decision, participant.id)
    return decision is None or decision.decision != "include"
