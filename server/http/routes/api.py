"""The participant API used by the browser (and by simulated participants).

Each route is `async` and hands its database work to one thread hop (`db.run` or
`as_participant`), so no request holds a connection while it waits for a thread.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Annotated

from fastapi import APIRouter, Header, Request
from perceptlab.server.catalog.adaptive_clips import AdaptiveClips
from perceptlab.server.catalog.pins import VersionedClips
from perceptlab.server.catalog.registry import Registry, Served
from perceptlab.server.config import Settings
from perceptlab.server.design.schema import Design
from perceptlab.server.http.deps import (
    DbDep,
    EventsDep,
    HeartbeatsDep,
    ReadsDep,
    RegistryDep,
    ServedDep,
    Token,
    WritesDep,
)
from perceptlab.server.http.page_config import PageConfig, page_config
from perceptlab.server.participation.adaptive import Pending, pending, progress
from perceptlab.server.participation.heartbeat import beat
from perceptlab.server.participation.installation import installation_secret
from perceptlab.server.participation.participants import Arrival, start_or_resume
from perceptlab.server.participation.responses import (
    add_event,
    calibrate,
    complete,
    plays_seen,
    save_response,
)
from perceptlab.server.participation.state import public_state
from perceptlab.server.schemas import (
    CalibrationCreate,
    CompletionPublic,
    EventCreate,
    ParticipantCreate,
    ParticipantPublic,
    ResponseCreate,
    ResponsePublic,
)
from perceptlab.server.store.models import Participant
from perceptlab.server.trust.limits import limit_starts
from perceptlab.server.trust.simulated import admit_simulated
from sqlalchemy.orm import Session

router = APIRouter(prefix="/api")


@router.get("/e/{slug}/config", response_model=PageConfig)
async def served_config(request: Request, served: ServedDep) -> PageConfig:
    """The page config of the version new participants start on (the one `/e/{slug}` embeds)."""
    _adaptive_clips(request).order_start(served.design)  # a session may start soon
    return page_config(served.design, served.version_number)


def _adaptive_clips(request: Request) -> AdaptiveClips:
    state = request.app.state
    return AdaptiveClips(getattr(state, "renderer", None), state.registry)


@router.post("/e/{slug}/participants", response_model=ParticipantPublic)
async def start(
    request: Request,
    body: ParticipantCreate,
    served: ServedDep,
    db: DbDep,
    registry: RegistryDep,
    user_agent: Annotated[str, Header()] = "",
) -> ParticipantPublic:
    """Start a session, or resume the one this client already has in this experiment."""
    # The participant's address: behind a proxy, uvicorn takes it from the forwarded headers of
    # the proxies it trusts (`perceptlab serve --forwarded-allow-ips`).
    address = request.client.host if request.client else ""
    settings = request.app.state.settings
    clips = _adaptive_clips(request)
    clips.check_startable(served.design)
    clips.order_start(served.design)
    reply, design, due = await db.run(
        _start, settings, served, registry, body, address, user_agent[:512], urgent=True
    )
    await clips.ready(design, reply, due, retry=reply.resume_secret is None)
    return reply


def _start(
    session: Session,
    settings: Settings,
    served: Served,
    registry: Registry,
    body: ParticipantCreate,
    address: str,
    user_agent: str,
) -> tuple[ParticipantPublic, Design, Pending | None]:
    exempt = frozenset(settings.rate_limit_exempt)
    limit_starts(
        session, address, settings.session_starts_per_minute, settings.session_start_burst, exempt
    )
    salt = installation_secret(session)
    arrival = Arrival(panel=body.panel, user_agent=user_agent, address=address, salt=salt)
    admit_simulated(served.design, body, settings.allow_simulated)
    participant, secret, trials = start_or_resume(session, served, body, arrival, settings)
    design = registry.design_of(participant.version_id, session)
    base = settings.clip_base_url
    reply = public_state(
        session,
        participant,
        design,
        served.clips,
        base,
        resume_secret=secret,
        new_trials=trials,
        # A participant of the served version (one just made, surely): its number is known.
        served_number=served.version_number
        if participant.version_id == served.version_id
        else None,
    )
    return reply, design, _adaptive(session, participant, design, reply)


@router.get("/participants/{token}", response_model=ParticipantPublic)
async def state(request: Request, token: Token, as_participant: ReadsDep) -> ParticipantPublic:
    """The session as stored; for an adaptive design the reply waits until the clips of the
    trial due exist (`adaptive_clips.py`)."""
    clips_of = request.app.state.registry.clips
    base = request.app.state.settings.clip_base_url
    reply, design, due = await as_participant(token, _state, clips_of, base, urgent=True)
    await _adaptive_clips(request).ready(design, reply, due)
    return reply


def _state(
    session: Session,
    participant: Participant,
    design: Design,
    clips_of: Callable[[str], VersionedClips | None],
    base: str | None,
) -> tuple[ParticipantPublic, Design, Pending | None]:
    reply = public_state(session, participant, design, clips_of(design.slug), base)
    reply.due_plays = plays_seen(session, participant, design, reply.next_index)
    return reply, design, _adaptive(session, participant, design, reply)


def _adaptive(
    session: Session, participant: Participant, design: Design, reply: ParticipantPublic
) -> Pending | None:
    """Mark an adaptive session's reply as such; its trial due, whose clips it waits for."""
    if design.adaptive is None:
        return None
    state = progress(session, participant, design)
    reply.adaptive = True
    reply.max_trials = state.max_trials(design)
    return pending(state, design)


@router.get("/participants/{token}/config", response_model=PageConfig)
async def participant_config(token: Token, as_participant: ReadsDep) -> PageConfig:
    """The page config of the participant's own version, which may be older than the served one:
    a session runs on the version it started on, and its answers are checked against it."""
    return await as_participant(token, _own_config, urgent=True)


def _own_config(_session: Session, participant: Participant, design: Design) -> PageConfig:
    return page_config(design, participant.version.number)


@router.post("/participants/{token}/responses", response_model=ResponsePublic)
async def respond(
    request: Request, body: ResponseCreate, token: Token, db: DbDep, registry: RegistryDep
) -> ResponsePublic:
    """Store one rating; acknowledged only once committed. Repeating it returns the stored one.
    An answer to an adaptive trial creates the next one and has its clips rendered ahead."""
    # The hot path: the token's lookup is part of the one query that checks the trial.
    clips = _adaptive_clips(request)
    return await db.run_autocommit(save_response, token, registry.design_of, body, clips)


@router.post("/participants/{token}/events", status_code=204)
async def event(body: EventCreate, token: Token, as_participant: EventsDep) -> None:
    # The events of a token this process knows are mostly stored by `save_route.EventRoute`.
    await as_participant(token, _without_design(add_event), body)


@router.post("/participants/{token}/heartbeat", status_code=204)
async def heartbeat(token: Token, as_participant: HeartbeatsDep) -> None:
    """The page is open and visible (the dashboard's *last seen*)."""
    await as_participant(token, _without_design(beat))


@router.post("/participants/{token}/calibration", status_code=204)
async def calibration(body: CalibrationCreate, token: Token, as_participant: WritesDep) -> None:
    """Store the screen's pixels per centimetre (a repeat replaces it)."""
    await as_participant(token, _without_design(calibrate), body)


@router.post("/participants/{token}/complete", response_model=CompletionPublic)
async def finish(token: Token, as_participant: WritesDep) -> CompletionPublic:
    """Mark the session done; say where the panel wants the participant sent."""
    return await as_participant(token, complete, urgent=True)


def _without_design(work):
    def call(session: Session, participant: Participant, _design: Design, *args):
        return work(session, participant, *args)

    return call
