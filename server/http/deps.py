"""FastAPI dependencies shared by the routes.

None of them touches the database: database work runs inside `Database.run`, one thread hop
with its own Session (see `perceptlab.server.store.db`), so these are all `async def` and cost no
thread hop of their own. A route that a token may call repeatedly takes its participant through
the dependency of its kind of call (`EventsDep`, `HeartbeatsDep`, `ReadsDep`, `WritesDep`),
which counts the call against the token's limit in that same hop (`token_limits.py`).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Annotated, Any, TypeVar

from fastapi import Depends, Path, Request
from perceptlab.server.catalog.registry import Registry, Served
from perceptlab.server.design.schema import Design
from perceptlab.server.participation.participants import find_participant
from perceptlab.server.refusal import Refusal
from perceptlab.server.store.db import Database
from perceptlab.server.store.models import Participant
from perceptlab.server.trust.token_limits import CallKind
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session

T = TypeVar("T")


async def get_db(request: Request) -> Database:
    return request.app.state.db


async def get_registry(request: Request) -> Registry:
    return request.app.state.registry


DbDep = Annotated[Database, Depends(get_db)]
RegistryDep = Annotated[Registry, Depends(get_registry)]


async def get_served(slug: Annotated[str, Path(max_length=64)], registry: RegistryDep) -> Served:
    served = registry.get(slug)
    if served is None:
        raise Refusal("not_found", "slug", f"no experiment '{slug}' is being served")
    return served


ServedDep = Annotated[Served, Depends(get_served)]
Token = Annotated[str, Path(min_length=20, max_length=64)]


class AsParticipant:
    """Runs work as the participant of a token, on that participant's own design version.

    ``await as_participant(token, work, *args)`` calls ``work(session, participant, design,
    *args)`` in the same thread hop that finds the participant (one hop, one Session);
    ``urgent=True`` where the participant waits on the reply (`Database.run`).
    """

    def __init__(
        self, db: Database, registry: Registry, limited: tuple[CallKind, Request] | None = None
    ) -> None:
        self.db, self.registry, self.limited = db, registry, limited

    async def __call__(
        self, token: str, work: Callable[..., T], *args: Any, urgent: bool = False
    ) -> T:
        return await self.db.run(self._in_session, token, work, args, urgent=urgent)

    def _in_session(
        self, session: Session, token: str, work: Callable[..., T], args: tuple[Any, ...]
    ) -> T:
        participant: Participant = find_participant(session, token)
        if self.limited is not None:
            kind, request = self.limited
            limits = request.app.state.token_limits
            limits.charge(session, participant.id, kind, request.method, request.scope["path"])
        design: Design = self.registry.design_of(participant.version_id, session)
        try:
            return work(session, participant, design, *args)
        except IntegrityError:
            # A withdrawal erased the participant while this work wrote a row of theirs (an
            # event, say): the foreign key refused it. Then the token names nobody, and the
            # request is refused as for any unknown token, not answered 503 for a retry.
            session.rollback()
            find_participant(session, token)
            raise


async def get_as_participant(db: DbDep, registry: RegistryDep) -> AsParticipant:
    return AsParticipant(db, registry)


AsParticipantDep = Annotated[AsParticipant, Depends(get_as_participant)]


def _limited(kind: CallKind) -> Callable[..., Any]:
    async def get(request: Request, db: DbDep, registry: RegistryDep) -> AsParticipant:
        return AsParticipant(db, registry, (kind, request))

    return get


EventsDep = Annotated[AsParticipant, Depends(_limited("events"))]
HeartbeatsDep = Annotated[AsParticipant, Depends(_limited("heartbeats"))]
ReadsDep = Annotated[AsParticipant, Depends(_limited("reads"))]
WritesDep = Annotated[AsParticipant, Depends(_limited("writes"))]
