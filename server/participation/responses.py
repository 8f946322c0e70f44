"""Saving a rating: checked against the participant's design, stored once, acknowledged on commit.

A response is unique per trial. Sending the same response again (same idempotency key) returns
the stored one instead of a second row, so a client may retry until it sees an acknowledgement.
"""

from __future__ import annotations

from collections.abc import Callable

from perceptlab.server.design.schema import Design, LikertScale, SliderScale
from perceptlab.server.panels.protocols import completion
from perceptlab.server.participation.adaptive import ClipService, next_trial
from perceptlab.server.participation.answer_statement import insert_if_due, store_if_due
from perceptlab.server.participation.completion import check_completion
from perceptlab.server.participation.events import insert_events, remember_participant
from perceptlab.server.participation.state import answered_indices, trial_count
from perceptlab.server.refusal import Refusal
from perceptlab.server.schemas import (
    RECORDED,
    CalibrationCreate,
    CompletionPublic,
    EventCreate,
    ResponseCreate,
    ResponsePublic,
)
from perceptlab.server.store.models import Event, Participant, Response, Trial, utcnow
from perceptlab.server.trust.quality import withheld
from sqlalchemy import (
    Connection,
    ScalarSelect,
    func,
    insert,
    select,
    update,
)
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session, aliased

# The participants this process has seen: token -> (their design version's design, number of
# trials). Neither ever changes once a session has started, so every instance may keep its own
# copy.
# Participants of adaptive designs are never in it: their trials are created as they answer,
# each in the transaction storing the answer before it (`_save_adaptive`).
_known: dict[str, tuple[Design, int]] = {}
_KNOWN_MAX = 100_000  # about 10 MB; emptied when full (a miss costs one slow-path save)


def save_response(
    connection: Connection,
    token: str,
    design_of: Callable[[int, Session], Design],
    sent: ResponseCreate,
    clips: ClipService | None = None,
) -> ResponsePublic:
    """Store `sent` for the participant of `token`; return what is stored (also for a repeated
    submit). `design_of(version_id, session)` gives the participant's own design; `clips` is
    told the clips of an adaptive trial the answer created, once committed, and gives the
    answered one's playing time.

    On `connection` each statement is its own transaction (`Database.run_autocommit`), so the
    hot path of every session is one round trip. For a participant this process knows, the
    design's checks (scale, plays) are made here, and one `INSERT ... SELECT ... ON CONFLICT DO
    NOTHING` stores the row only if the token, the trial, the open session and the due trial all
    match in the database (a trial's row is unique, so a concurrent repeat stores nothing more).
    Whatever that statement does not store (a repeat, a trial
    not due, a completed session, a token this process has not seen yet) goes through
    :func:`_save_checked`, which says why or answers with the stored row.
    """
    known = _known.get(token)
    if known is not None:
        design, total = known
        if _value_refusal(design, sent) is None:
            received_at = utcnow()
            params = {name: getattr(sent, name) for name in RECORDED}
            params.update(
                token=token,
                trial_index=sent.trial_index,
                idempotency_key=sent.idempotency_key,
                received_at=received_at,
            )
            if store_if_due(connection, params, sent.events):
                return ResponsePublic(
                    trial_index=sent.trial_index,
                    value=sent.value,
                    received_at=received_at,
                    duplicate=False,
                    next_index=_due(sent.trial_index + 1, total),
                )
    with Session(connection, expire_on_commit=False) as session:  # only off the fast path
        return _save_checked(session, token, design_of, sent, clips)


def _save_checked(
    session: Session,
    token: str,
    design_of: Callable[[int, Session], Design],
    sent: ResponseCreate,
    clips: ClipService | None = None,
) -> ResponsePublic:
    """The save with every check made in Python, each refusal saying what is wrong: the
    participant, the trial with any stored answer and the progress in one query, then the
    insert."""
    # Aliases: the outer query joins Trial and Response too, and must not be correlated to them.
    trial, response = aliased(Trial), aliased(Response)
    answered = (
        select(func.count())
        .select_from(response)
        .where(response.participant_id == Participant.id)
        .scalar_subquery()
    )
    total = (
        select(func.count()).select_from(trial).where(trial.participant_id == Participant.id)
    ).scalar_subquery()
    found = session.execute(
        select(
            Participant, Trial.id, Trial.procedure, Trial.alternatives, Response, answered, total
        )
        .outerjoin(
            Trial, (Trial.participant_id == Participant.id) & (Trial.index == sent.trial_index)
        )
        .outerjoin(Response, Response.trial_id == Trial.id)
        .where(Participant.token == token)
    ).first()
    if found is None:
        raise Refusal("not_found", "token", "no participant has this token")
    participant, trial_id, procedure, alternatives, stored, answered, total = found
    design = design_of(participant.version_id, session)
    if design.adaptive is None:
        if len(_known) >= _KNOWN_MAX:
            _known.clear()
        _known[token] = (design, total)
    if trial_id is None:
        raise Refusal(
            "not_found", "trial_index", f"this participant has no trial {sent.trial_index}"
        )
    if stored is not None:
        return _repeat(stored, sent, _due(answered, total))
    _check(participant, design, sent, _due(answered, total))
    row = {
        "trial_id": trial_id,
        "participant_id": participant.id,
        "idempotency_key": sent.idempotency_key,
        **{name: getattr(sent, name) for name in RECORDED},
        "received_at": utcnow(),
    }
    if procedure is not None:
        played = _playing_time(design, alternatives, clips)
        return _save_adaptive(session, token, participant, design, sent, row, clips, played)
    try:  # a Core insert: no unit of work and no RETURNING, the row is all known here
        session.execute(insert(Response).values(**row))
        if sent.events:
            insert_events(session, participant.id, sent.events, row["received_at"])
        session.commit()
    except IntegrityError:  # a concurrent retry of the same trial won: answer with its row
        return _concurrent_repeat(session, participant, sent, trial_id)
    # Only the due trial is ever stored, so one more is answered now.
    return ResponsePublic(
        trial_index=sent.trial_index,
        value=sent.value,
        received_at=row["received_at"],
        duplicate=False,
        next_index=_due(answered + 1, total),
    )


def _save_adaptive(
    session: Session,
    token: str,
    participant: Participant,
    design: Design,
    sent: ResponseCreate,
    row: dict,
    clips: ClipService | None,
    played: float,
) -> ResponsePublic:
    """Store the answer to an adaptive trial and create the trial it leads to (if a procedure
    still runs) in one transaction: no answer is stored without its follow-up decided.

    The answer's row goes first, by the one-statement insert that stores it only if the session
    is still open and the trial still due (a withdrawal or a concurrent answer since the checks
    above stores nothing): a concurrent answer to the same trial waits for this transaction and
    stores nothing, so one next trial is created; and should two transactions still reach the
    same next index, the trials' unique (participant, index) makes the second a repeat."""
    connection = session.connection()
    session.commit()  # ends the autocommit reads; the statements below are one transaction
    if connection.in_transaction():
        connection.commit()
    connection.execution_options(isolation_level=connection.default_isolation_level)
    params = {name: row[name] for name in (*RECORDED, "idempotency_key", "received_at")}
    params.update(token=token, trial_index=sent.trial_index)
    statement = insert_if_due(connection.dialect.name)
    try:  # on the session's connection, in its transaction (not an ORM bulk insert)
        if session.connection().execute(statement, params).first() is None:
            return _concurrent_repeat(session, participant, sent, row["trial_id"])
        if sent.events:
            insert_events(session, participant.id, sent.events, row["received_at"])
        if played:  # the answered trial's clips count in the session's minimum playing time
            session.execute(
                update(Participant)
                .where(Participant.id == participant.id)
                .values(min_seconds=func.coalesce(Participant.min_seconds, 0.0) + played)
            )
        created = next_trial(session, participant, design)
        session.commit()
    except IntegrityError:
        return _concurrent_repeat(session, participant, sent, row["trial_id"])
    if created is not None and clips is not None:
        clips.order(design, created.clips, created.ahead)
    return ResponsePublic(
        trial_index=sent.trial_index,
        value=sent.value,
        received_at=row["received_at"],
        duplicate=False,
        next_index=created.trial.index if created is not None else None,
    )


def _playing_time(design: Design, alternatives: list[dict], clips: ClipService | None) -> float:
    """Seconds an adaptive trial's clips play (`completion.py` counts them once answered: they
    are known only once the trial is created)."""
    if clips is None:
        return 0.0
    return sum(clips.seconds(design, alternative["file"]) or 0.0 for alternative in alternatives)


def _concurrent_repeat(
    session: Session, participant: Participant, sent: ResponseCreate, trial_id: int
) -> ResponsePublic:
    """The answer to a save that lost to a concurrent one: the row that one stored."""
    session.rollback()
    stored = session.scalar(select(Response).where(Response.trial_id == trial_id))
    if stored is None:  # the session changed meanwhile (withdrawn, ...): a retry says how
        raise Refusal(
            "unavailable", "trial_index", "the answer was not stored: send it again", retry_after=1
        )
    answered, total = session.execute(select(*_counts(participant))).one()
    return _repeat(stored, sent, _due(answered, total))


def _check(participant: Participant, design: Design, sent: ResponseCreate, due: int | None) -> None:
    if participant.completed_at is not None:
        raise Refusal("conflict", "trial_index", "this session is already completed")
    _refuse_withdrawn(participant)
    refusal = _value_refusal(design, sent)
    if refusal is not None:
        raise refusal
    if sent.trial_index != due:
        raise Refusal(
            "conflict", "trial_index", f"trial {sent.trial_index} is not due; trial {due} is"
        )


def _refuse_withdrawn(participant: Participant) -> None:
    # Under `withdrawal: keep` the session's rows stay, but the session has ended.
    if participant.withdrawn_at is not None:
        raise Refusal("conflict", "token", "the participant withdrew: this session has ended")


def _value_refusal(design: Design, sent: ResponseCreate) -> Refusal | None:
    """What the design says against the sent value and plays (None: nothing)."""
    if design.scales is None:
        if sent.scales is not None:
            return Refusal("invalid", "scales", "this design has one scale: send only 'value'")
        if design.trial == "choice" and not design.first_scale.accepts(sent.value):
            return Refusal("invalid", "value", "value must be 1 (the first clip) or 2 (the second)")
        if not design.first_scale.accepts(sent.value):
            return Refusal("invalid", "value", _scale_text(design.first_scale, "value"))
    else:
        names = [scale.name for scale in design.scales]
        if sent.scales is None or sorted(sent.scales) != sorted(names):
            return Refusal("invalid", "scales", f"scales must give a value for {', '.join(names)}")
        for scale in design.scales:
            if not scale.accepts(sent.scales[scale.name]):
                return Refusal("invalid", "scales", _scale_text(scale, f"scales.{scale.name}"))
        if sent.value != sent.scales[names[0]]:
            return Refusal("invalid", "value", f"value must be the first scale's ({names[0]})")
    if not design.playback.replays and sent.plays > 1:
        return Refusal("invalid", "plays", "this design allows no replays: plays must be 1")
    if sent.plays > design.playback.max_plays:
        return Refusal("invalid", "plays", f"plays must be at most {design.playback.max_plays}")
    return None


def _scale_text(scale: LikertScale | SliderScale, field: str) -> str:
    if scale.type == "likert":
        return f"{field} must be an integer from 1 to {scale.points}"
    return f"{field} must be between {scale.min} and {scale.max}"


def _counts(participant: Participant) -> tuple[ScalarSelect[int], ScalarSelect[int]]:
    """The participant's answered responses and trials, as subqueries of one statement."""
    answered = (
        select(func.count())
        .select_from(Response)
        .where(Response.participant_id == participant.id)
        .scalar_subquery()
    )
    total = select(func.count()).where(Trial.participant_id == participant.id).scalar_subquery()
    return answered, total


def _due(answered: int, total: int) -> int | None:
    # Trials are numbered 0..n-1 and answered in order, so the count is the next index.
    return answered if answered < total else None


def _repeat(stored: Response, sent: ResponseCreate, next_index: int | None) -> ResponsePublic:
    if stored.idempotency_key != sent.idempotency_key:
        raise Refusal("conflict", "trial_index", f"trial {sent.trial_index} is already answered")
    return ResponsePublic(
        trial_index=sent.trial_index,
        value=stored.value,
        received_at=stored.received_at,
        duplicate=True,
        next_index=next_index,
    )


def complete(session: Session, participant: Participant, design: Design) -> CompletionPublic:
    """Mark the session completed once every trial is answered (and `check_completion` lets
    it); repeating it changes nothing."""
    if participant.completed_at is None:
        _refuse_withdrawn(participant)
        missing = trial_count(session, participant) - len(answered_indices(session, participant))
        if missing:
            raise Refusal("conflict", "token", f"{missing} trial(s) are not answered yet")
        check_completion(session, participant, design)  # timing and quota (completion.py)
        participant.completed_at = utcnow()
        session.commit()
    if withheld(session, participant):  # the design's `quality:` rules (quality.py)
        return CompletionPublic(
            completion_code=None, completed_at=participant.completed_at, held=True
        )
    code = participant.completion_code
    target = completion(
        design, code, participant.panel, participant.client_id, pilot=participant.pilot
    )
    return CompletionPublic(completion_code=code, completed_at=participant.completed_at, **target)


def calibrate(session: Session, participant: Participant, sent: CalibrationCreate) -> None:
    """Store the screen's pixels per centimetre as the card match measured them."""
    participant.calibration = sent.model_dump()
    session.commit()


# The event the page records each time a trial's clips have played to their end.
PLAYED = "played"


def plays_seen(
    session: Session, participant: Participant, design: Design, index: int | None
) -> int:
    """How often the clips of trial `index` played, as the page's `played` events say: the
    highest count one reports (an event sent again after a lost reply is stored twice), at most
    as many as the design allows; 0 for no trial."""
    if index is None:
        return 0
    details = session.scalars(
        select(Event.detail).where(
            Event.participant_id == participant.id,
            Event.trial_index == index,
            Event.kind == PLAYED,
        )
    ).all()
    counts = [d.get("plays") for d in details if isinstance(d, dict)]
    seen = max((n for n in counts if type(n) is int and n > 0), default=0)
    playback = design.playback
    return min(seen, playback.max_plays if playback.replays else 1)


def add_event(session: Session, participant: Participant, sent: EventCreate) -> None:
    remember_participant(participant.token, participant.id)
    session.add(
        Event(
            participant_id=participant.id,
            trial_index=sent.trial_index,
            kind=sent.kind,
            detail=sent.detail,
            client_time=sent.client_time,
        )
    )
    session.commit()
