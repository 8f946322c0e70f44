"""Starting and resuming a participant's session (what its page is then told: `state.py`)."""

from __future__ import annotations

import secrets
from dataclasses import dataclass, replace

from perceptlab.server.catalog.registry import Served
from perceptlab.server.config import Settings
from perceptlab.server.design.schedule import PlannedTrial, clip_files, schedule
from perceptlab.server.design.schema import Design
from perceptlab.server.panels.protocols import panel_params
from perceptlab.server.panels.verification import ProlificCheck, prolific_check
from perceptlab.server.participation.adaptive import start_procedures
from perceptlab.server.participation.assignment import (
    assign_cell,
    counts_places,
    lock_experiment,
)
from perceptlab.server.participation.identity import (
    Identity,
    check_resume,
    identify,
    new_secret,
    secret_hash,
)
from perceptlab.server.participation.installation import keyed_hash
from perceptlab.server.participation.recruiting import refuse_closed
from perceptlab.server.participation.start_statement import Guard, insert_new, look_up
from perceptlab.server.refusal import Refusal
from perceptlab.server.schemas import ParticipantCreate
from perceptlab.server.store.models import (
    Experiment,
    ExperimentVersion,
    Participant,
    utcnow,
)
from perceptlab.server.trust.address_places import refuse_crowded_address
from perceptlab.server.trust.tombstones import REFUSAL as BURIED
from perceptlab.server.trust.tombstones import tombstone_key
from sqlalchemy import or_, select
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session


@dataclass(frozen=True)
class Arrival:
    """What a new participant brings: the panel's parameters and where they come from."""

    panel: dict[str, str]
    user_agent: str
    address: str
    salt: str  # the installation's secret: the stored hash cannot be reversed to an address
    device_class: str | None = None  # "desktop" or "touch", as the page found it

    @property
    def device(self) -> str:
        """A keyed hash of the address and browser, for the `same_device` exclusion rule."""
        return keyed_hash(self.salt, "device", self.address, self.user_agent)

    @property
    def address_key(self) -> str:
        """A keyed hash of the address alone, for the places one address holds."""
        return keyed_hash(self.salt, "address", self.address)


def device_refusal(design: Design, device_class: str) -> str:
    """Why a device is turned away, as stored and said (no one's identity in it)."""
    return f"this study is taken on {' or '.join(design.devices)} devices, not {device_class}"


def find_participant(session: Session, token: str) -> Participant:
    participant = session.scalar(select(Participant).where(Participant.token == token))
    if participant is None:
        raise Refusal("not_found", "token", "no participant has this token")
    return participant


def start_or_resume(
    session: Session,
    served: Served,
    visit: ParticipantCreate,
    arrival: Arrival,
    settings: Settings | None = None,
) -> tuple[Participant, str | None, list[PlannedTrial] | None]:
    """The participant this start request identifies (`identity.py`), created if new, the
    resume secret to give the browser (only when the server made it: the page sends its own)
    and, for a new participant of a design without adaptive procedures, the trials just stored
    (:func:`public_state` then needs no query for them; None on a resume).

    An identity takes an experiment once (any version): a later start resumes it, but only with
    the secret of the browser that started it. People who took an experiment listed in
    `exclude_participants_of` (by identity or by browser) are turned away, and so is an identity
    that withdrew or was erased (`tombstones.py`). A new Prolific participant is checked with
    Prolific when `settings` has a token (`panels/verification.py`); an unverified one counts
    against its address's places (`address_places.py`).
    """
    design = served.design
    if visit.device_class is not None and visit.device_class not in design.devices:
        raise Refusal("excluded", "device_class", device_refusal(design, visit.device_class))
    identity = identify(design, visit)
    panel = arrival.panel
    if identity.panel_id is not None:  # stored as the panel's id is (its case)
        panel = {**panel, str(panel_params(design)[0]): identity.panel_id}
    arrival = replace(arrival, device_class=visit.device_class, panel=panel)
    experiment_id = served.experiment_id
    # On PostgreSQL the read is a statement of its own (no BEGIN, no ROLLBACK), and so is the
    # write where one statement makes the participant (`start_statement.py`).
    postgresql = session.get_bind().dialect.name == "postgresql"
    one_statement = postgresql and not counts_places(design) and design.adaptive is None
    # A bot's made-up id is on no panel: where the server allows bots it is taken as it comes.
    bot = visit.simulated and settings is not None and settings.allow_simulated
    check = None if bot else _panel_check(settings, design, identity)
    key = None if identity.pilot else tombstone_key(session, design.slug, identity.client_id)
    secret = visit.resume_secret or new_secret()
    if postgresql:
        _autocommit(session)
    excluding = bool(design.exclude_participants_of) and not identity.pilot
    if one_statement and check is None and not excluding:
        # The whole start in one statement, its reads its guard; where it makes no one (a
        # resume, a refusal) the read below says why. Only a design that counts no places,
        # asks no panel and excludes no other study's participants.
        try:
            made = _create(
                session, served, experiment_id, identity, secret, arrival, None,
                visit.simulated, Guard(identity.pilot, key),
            )  # fmt: skip
        except IntegrityError:  # the same identity started twice at once: the first is kept
            session.rollback()
            _autocommit(session)
            made = None
        if made is not None:
            return made[0], None if visit.resume_secret else secret, made[1]
    found = look_up(session, experiment_id, identity.client_id, key)
    if found.existing is not None:
        return _resume(session, found.existing, visit, design), None, None
    refuse_closed(found.recruiting, pilot=identity.pilot)  # paused or closed: no new ones
    if not identity.pilot:
        _refuse_participants_of_excluded(session, design, identity)
        if found.buried:
            raise Refusal("excluded", "client_id", BURIED)
    # End the read where it matters: the panel is asked with no connection held (the commit
    # gives it back; Prolific may take a moment), and a write under the experiment's lock
    # begins its transaction with the lock (on SQLite a read's snapshot cannot take the write
    # lock once another writer has committed).
    if check is not None or not one_statement:
        session.commit()
    verified = bot or _verify(check, design, identity, arrival)
    cap = None if verified or identity.pilot else _address_cap(settings, arrival)
    if one_statement and check is not None:
        _autocommit(session)
    try:
        made = _create(
            session, served, experiment_id, identity, secret, arrival, cap, visit.simulated
        )
        assert made is not None, "an unguarded write makes its participant"
        participant, planned = made
        session.commit()
    except IntegrityError:  # the same identity started twice at once: keep the first
        session.rollback()
        found = look_up(session, experiment_id, identity.client_id, None)
        assert found.existing is not None, "the identity's first session is stored"
        return _resume(session, found.existing, visit, design), None, None
    stored = planned if design.adaptive is None else None  # an adaptive one has one trial more
    return participant, None if visit.resume_secret else secret, stored


def _autocommit(session: Session) -> None:
    """Give `session` a connection on which each statement commits on its own (PostgreSQL):
    a statement that reads or writes alone then costs one round trip."""
    session.commit()  # a connection the session holds goes back to the pool; a new one is taken
    session.connection(execution_options={"isolation_level": "AUTOCOMMIT"})


def _resume(
    session: Session, participant_id: int, visit: ParticipantCreate, design: Design
) -> Participant:
    existing = session.get(Participant, participant_id)
    assert existing is not None, "a participant just found"
    if existing.withdrawn_at is not None:
        raise Refusal("excluded", "client_id", "you withdrew from this study")
    return check_resume(existing, visit.resume_secret, design)


def _panel_check(
    settings: Settings | None, design: Design, identity: Identity
) -> ProlificCheck | None:
    """The panel's check of a new participant, where there is one to ask (else None)."""
    check = prolific_check(settings) if settings is not None else None
    if check is None or design.recruitment != "prolific" or identity.panel_id is None:
        return None
    return check


def _verify(
    check: ProlificCheck | None, design: Design, identity: Identity, arrival: Arrival
) -> bool:
    """Whether the panel confirmed this new participant (a Refusal if it denies them)."""
    if check is None or identity.panel_id is None:
        return False
    check.admit(design.slug, arrival.panel.get("STUDY_ID"), identity.panel_id)
    return True


def _address_cap(settings: Settings | None, arrival: Arrival) -> int | None:
    """How many unverified places the arrival's address may hold (None: any number)."""
    if settings is None or arrival.address in settings.rate_limit_exempt:
        return None
    return settings.places_per_address


def _refuse_participants_of_excluded(session: Session, design: Design, identity: Identity) -> None:
    if not design.exclude_participants_of:
        return
    ids = session.scalars(
        select(Experiment.id).where(Experiment.slug.in_(design.exclude_participants_of))
    ).all()
    if not ids:
        return
    browser = identity.browser_id
    took_part = session.scalar(
        select(Participant.id)
        .join(ExperimentVersion)
        .where(
            ExperimentVersion.experiment_id.in_(ids),
            Participant.pilot.is_(False),
            or_(
                Participant.client_id == identity.client_id,
                Participant.browser_id == browser,
                Participant.client_id == browser,  # a link design's participant is its browser
            ),
        )
        .limit(1)
    )
    if took_part is not None:
        raise Refusal(
            "excluded", "client_id", "you took part in a related study, so you cannot take this one"
        )


def _create(
    session: Session,
    served: Served,
    experiment_id: int,
    identity: Identity,
    secret: str,
    arrival: Arrival,
    cap: int | None,
    simulated: bool = False,
    guard: Guard | None = None,
) -> tuple[Participant, list[PlannedTrial]] | None:
    """The new participant (its row and trials stored, not committed) and its trials; None
    where the `guard` held the write back."""
    design = served.design
    if counts_places(design) or design.adaptive is not None:
        lock_experiment(session, experiment_id)  # places are counted one start at a time
    if cap is not None:
        refuse_crowded_address(session, design, experiment_id, arrival.address_key, cap)
    between = assign_cell(session, design, experiment_id, pilot=identity.pilot)
    seed = secrets.randbelow(2**31)
    planned = schedule(design, seed, between)
    row = {
        "version_id": served.version_id,
        "token": secrets.token_urlsafe(32),
        "client_id": identity.client_id,
        "browser_id": identity.browser_id,
        "resume_hash": secret_hash(secret),
        "pilot": identity.pilot,
        "seed": seed,
        "between": between,
        "user_agent": arrival.user_agent[:512],
        "panel": arrival.panel,
        "device": arrival.device,
        "address": arrival.address_key,
        "completion_code": _completion_code(design, identity),
        "device_class": arrival.device_class,
        "min_seconds": _playing_time(served, planned),
        "simulated": simulated,
        "started_at": utcnow(),
    }
    trials = [
        {
            "index": trial.index,
            "block": trial.block,
            "stimulus": trial.stimulus,
            "levels": trial.levels,
            "practice": trial.practice,
            "catch": trial.catch,
            "alternatives": None if trial.alternatives is None else list(trial.alternatives),
            "order": trial.order,
        }
        for trial in planned
    ]
    stored = insert_new(session, experiment_id, row, trials, guard)
    if stored is None:
        return None
    participant_id, same_browser_as = stored
    # Not loaded back: the row is what was just written (nothing else reads it in this start).
    participant = Participant(id=participant_id, same_browser_as=same_browser_as, **row)
    start_procedures(session, participant, design, len(planned))
    return participant, planned


def _completion_code(design: Design, identity: Identity) -> str:
    """48 random bits, unless the design fixes one code for all (a Prolific study's redirect
    must carry the code set up on Prolific); a pilot never gets the fixed code."""
    if design.completion_code and not identity.pilot:
        return design.completion_code
    return secrets.token_hex(6).upper()


def _playing_time(served: Served, planned: list[PlannedTrial]) -> float:
    """Seconds the clips of these trials take to play once each (both clips of a choice trial;
    a clip of unknown length counts 0): no session that plays them through completes sooner."""
    files = {stimulus.id: stimulus.file for stimulus in served.design.every_stimulus}
    shown = [file for trial in planned for file in clip_files(trial, files)]
    # Each clip's length read once (a lookup stats its file), summed in the trials' order.
    seconds = {file: served.clips.seconds(file) or 0.0 for file in set(shown)}
    return sum(seconds[file] for file in shown)
