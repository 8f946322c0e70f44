"""FastAPI dependencies shared by the routes."""

from __future__ import annotations

from collections.abc import Iterator
from typing import Annotated

from fastapi import Depends, Path, Request
from sqlalchemy.orm import Session

from server.design import Design
from server.errors import not_found
from server.models import Participant
from server.participants import find_participant
from server.registry import Registry, Served


def get_session(request: Request) -> Iterator[Session]:
    with request.app.state.sessions() as session:
        yield session


def get_registry(request: Request) -> Registry:
    return request.app.state.registry


SessionDep = Annotated[Session, Depends(get_session)]
RegistryDep = Annotated[Registry, Depends(get_registry)]


def get_served(slug: Annotated[str, Path(max_length=64)], registry: RegistryDep) -> Served:
    served = registry.get(slug)
    if served is None:
        raise not_found("slug", f"no experiment '{slug}' is being served")
    return served


def get_participant(
    token: Annotated[str, Path(min_length=20, max_length=64)], session: SessionDep
) -> Participant:
    return find_participant(session, token)


ServedDep = Annotated[Served, Depends(get_served)]
ParticipantDep = Annotated[Participant, Depends(get_participant)]


def get_participant_design(
    participant: ParticipantDep, session: SessionDep, registry: RegistryDep
) -> Design:
    return registry.design_of(participant.version_id, session)


ParticipantDesignDep = Annotated[Design, Depends(get_participant_design)]
