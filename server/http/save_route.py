"""The save of a rating, and an event, without FastAPI's per-request machinery, for the requests
that need none.

`POST /api/participants/{token}/responses` is the request a session sends most (one per trial),
with the page's `played` event beside it (`.../events`). FastAPI resolves their dependencies,
builds a `Request`, validates the body and then the reply again against the response model on
every call: about as much CPU as storing the row. These plain ASGI routes, routed before every
other route (`install_save_route`), do only what the routes' code does: a JSON body is parsed
and validated with the same model (`model_validate`, as FastAPI validates a body), the same
work runs in the same thread hop (`save_response`; for an event of a known token,
`events.insert_event`), and the reply is the same (the response model's JSON; a 204). A
refusal or a database error is raised to the app's exception handlers, as from the route.

Anything out of the ordinary goes to the FastAPI route itself, with the body as read: another
content type, a body that is not a JSON object or does not validate, a token of the wrong
length, an event whose token this process does not know yet or whose lease of the events limit
is spent. So their 422s (and the OpenAPI schema, which documents those routes) stay FastAPI's
own.
"""

from __future__ import annotations

import json
from typing import Any

from fastapi import FastAPI
from perceptlab.server.catalog.adaptive_clips import AdaptiveClips
from perceptlab.server.participation.events import insert_event, known_participant_id
from perceptlab.server.participation.responses import save_response
from perceptlab.server.schemas import EventCreate, ResponseCreate
from pydantic import BaseModel, ValidationError
from starlette.routing import Match, Route
from starlette.types import Message, Receive, Scope, Send

PATH = "/api/participants/{token}/responses"
EVENTS_PATH = "/api/participants/{token}/events"
TOKEN_LENGTHS = range(20, 65)  # the route's `Token`: Path(min_length=20, max_length=64)
_JSON_HEADERS = [(b"content-type", b"application/json")]
_DECLINED = "perceptlab.save_route.declined"  # a scope key: route this request past SaveRoute


def install_save_route(app: FastAPI) -> None:
    """Route the API's saves and events through :class:`SaveRoute` and :class:`EventRoute`
    first."""
    app.router.routes[:0] = [SaveRoute(app), EventRoute(app)]


class FastRoute(Route):
    """A route matched before every other, for the ordinary requests of one API route; it
    declines (matches nothing) once it has handed a request back to the app's routes."""

    path_of: str
    model: type[BaseModel]

    def __init__(self, app: FastAPI) -> None:
        super().__init__(self.path_of, self._serve, methods=["POST"])
        self.app = self._serve  # a plain ASGI callable, not a Request -> Response endpoint
        self.router = app.router

    def matches(self, scope: Scope) -> tuple[Match, Scope]:
        if scope.get(_DECLINED):
            return Match.NONE, {}
        return super().matches(scope)

    async def answer(self, scope: Scope, sent: Any) -> tuple[int, bytes] | None:
        """The status and JSON body of the reply (b"": none), or None: hand the request on."""
        raise NotImplementedError

    async def _serve(self, scope: Scope, receive: Receive, send: Send) -> None:
        body = await _read(receive)
        if body is None:  # the client went away before it had sent the body: no one to answer
            return
        sent = _ordinary(scope, body, self.model)
        reply = None if sent is None else await self.answer(scope, sent)
        if reply is None:
            return await self._by_fastapi(scope, body, send)
        status, content = reply
        headers = list(_JSON_HEADERS)
        if content:
            headers.append((b"content-length", str(len(content)).encode()))
        await send({"type": "http.response.start", "status": status, "headers": headers})
        await send({"type": "http.response.body", "body": content})

    async def _by_fastapi(self, scope: Scope, body: bytes, send: Send) -> None:
        """The request routed again past this route, to the FastAPI route, its body
        replayed."""
        replayed = False

        async def receive() -> Message:
            nonlocal replayed
            if replayed:
                return {"type": "http.disconnect"}
            replayed = True
            return {"type": "http.request", "body": body, "more_body": False}

        scope[_DECLINED] = True
        await self.router(scope, receive, send)


class SaveRoute(FastRoute):
    """`POST /api/participants/{token}/responses`: every ordinary save."""

    path_of, model = PATH, ResponseCreate

    async def answer(self, scope: Scope, sent: ResponseCreate) -> tuple[int, bytes]:
        state = scope["app"].state
        clips = AdaptiveClips(getattr(state, "renderer", None), state.registry)
        token = scope["path_params"]["token"]
        reply = await state.db.run_autocommit(
            save_response, token, state.registry.design_of, sent, clips
        )
        return 200, reply.model_dump_json(by_alias=True).encode()


class EventRoute(FastRoute):
    """`POST /api/participants/{token}/events`: the events of a token whose event this
    process stored before, while its lease of the token's events limit has calls left
    (`events.py`); the others are handed on (the participant looked up, the limit charged)."""

    path_of, model = EVENTS_PATH, EventCreate

    async def answer(self, scope: Scope, sent: EventCreate) -> tuple[int, bytes] | None:
        state = scope["app"].state
        token = scope["path_params"]["token"]
        known = known_participant_id(token)
        if known is None or not state.token_limits.spend(known, "events"):
            return None
        await state.db.run_autocommit(insert_event, token, known, sent)
        return 204, b""


async def _read(receive: Receive) -> bytes | None:
    chunks = []
    while True:
        message = await receive()
        if message["type"] != "http.request":  # http.disconnect
            return None
        chunks.append(message.get("body", b""))
        if not message.get("more_body", False):
            return b"".join(chunks)


def _ordinary(scope: Scope, body: bytes, model: type[BaseModel]) -> Any:
    """The body as the route would take it, or None: let the route itself answer."""
    if len(scope["path_params"].get("token", "")) not in TOKEN_LENGTHS:
        return None
    kinds = [value for name, value in scope["headers"] if name == b"content-type"]
    if kinds != [b"application/json"]:
        return None
    try:
        parsed = json.loads(body)
    except ValueError:
        return None
    if not isinstance(parsed, dict):
        return None
    try:
        return model.model_validate(parsed)
    except ValidationError:
        return None
