"""The participant's own choices through the API: questionnaire answers, stopping and
withdrawing; and the visits a design's `devices:` turns away, counted without anyone's
identity."""

from __future__ import annotations

from typing import Annotated, Literal

from fastapi import APIRouter, Request
from perceptlab.server.catalog.registry import Served
from perceptlab.server.config import Settings
from perceptlab.server.http.deps import AsParticipantDep, DbDep, ReadsDep, ServedDep, Token
from perceptlab.server.participation.answers import answered, save_answers
from perceptlab.server.participation.participants import device_refusal
from perceptlab.server.participation.withdrawal import withdraw
from perceptlab.server.schemas import Storable
from perceptlab.server.store.models import RefusedDevice
from perceptlab.server.trust.limits import limit_starts
from pydantic import BaseModel, ConfigDict, Field
from sqlalchemy.orm import Session

router = APIRouter(prefix="/api")


class DeviceVisit(BaseModel):
    model_config = ConfigDict(extra="forbid")

    device_class: Literal["desktop", "touch"]


class AnswersCreate(BaseModel):
    model_config = ConfigDict(extra="forbid")

    answers: Annotated[
        dict[
            str,
            Annotated[str, Field(max_length=1000)] | Annotated[int, Field(ge=-(10**9))] | None,
        ],
        Storable,
    ] = Field(max_length=50)


@router.post("/participants/{token}/answers")
async def answer(body: AnswersCreate, token: Token, as_participant: AsParticipantDep) -> dict:
    """Answers to questionnaire items (`questions:`), all checked before any is stored."""
    return await as_participant(token, save_answers, body.answers)


@router.get("/participants/{token}/answers")
async def answers(token: Token, as_participant: ReadsDep) -> dict:
    """Which items the participant has answered (so a reload asks only the rest)."""
    return await as_participant(token, _answered)


def _answered(session: Session, participant, _design) -> dict:
    return answered(session, participant)


@router.post("/participants/{token}/withdraw")
async def withdraw_session(token: Token, as_participant: AsParticipantDep) -> dict:
    """Stop for good: the participant's rows are erased (`withdrawal: delete`, the default) or
    kept and marked withdrawn (`keep`). Says which, and whether a panel task is to be returned."""
    return await as_participant(token, withdraw)


@router.post("/e/{slug}/device-refusals")
async def refused_device(request: Request, body: DeviceVisit, served: ServedDep, db: DbDep) -> dict:
    """A visit on a device the design leaves out: stored with the reason it was told (a device
    the design admits is not stored, and says so). Limited like session starts."""
    address = request.client.host if request.client else ""
    settings = request.app.state.settings
    return await db.run(_record_refusal, settings, served, address, body.device_class, urgent=True)


def _record_refusal(
    session: Session, settings: Settings, served: Served, address: str, device_class: str
) -> dict:
    exempt = frozenset(settings.rate_limit_exempt)
    limit_starts(
        session, address, settings.session_starts_per_minute, settings.session_start_burst, exempt
    )
    design = served.design
    if device_class in design.devices:
        return {"refused": False, "reason": None}
    reason = device_refusal(design, device_class)
    session.add(RefusedDevice(experiment=design.slug, device_class=device_class, reason=reason))
    session.commit()
    return {"refused": True, "reason": reason}
