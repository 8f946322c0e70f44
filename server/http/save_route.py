"""The save of a rating without FastAPI's per-request machinery, for the requests that need none.

`POST /api/participants/{token}/responses` is the request a session sends most (one per trial).
FastAPI resolves its dependencies, builds a `Request`, validates the body and then the reply
again against the response model on every call: about as much CPU as storing the row. This
plain ASGI endpoint, routed before every other route (`install_save_route`), does only what
the route's code does: a JSON body is parsed and validated with the same model
(`ResponseCreate.model_validate`, as FastAPI validates a body), the same `save_response` runs in
the same thread hop, and the reply is the same bytes (the response model's JSON). A refusal or a
database error is raised to the app's exception handlers, as from the route.

Anything out of the ordinary goes to the FastAPI route itself, with the body as read: another
content type, a body that is not a JSON object or does not validate, a token of the wrong
length. So its 422s (and the OpenAPI schema, which documents that route) stay FastAPI's own.
"""

from __future__ import annotations

import json

from fastapi import FastAPI
from perceptlab.server.catalog.adaptive_clips import AdaptiveClips
from perceptlab.server.participation.responses import save_response
from perceptlab.server.schemas import ResponseCreate
from pydantic import ValidationError
from starlette.routing import Match, Route
from starlette.types import Message, Receive, Scope, Send

PATH = "/api/participants/{token}/responses"
TOKEN_LENGTHS = range(20, 65)  # the route's `Token`: Path(min_length=20, max_length=64)
_JSON_HEADERS = [(b"content-type", b"application/json")]
_DECLINED = "perceptlab.save_route.declined"  # a scope key: route this request past SaveRoute


def install_save_route(app: FastAPI) -> None:
    """Route the API's saves through :class:`SaveRoute` first."""
    app.router.routes.insert(0, SaveRoute(app))


class SaveRoute(Route):
    """The save's route, matched before every other; declines (matches nothing) when the
    request has been handed back to the app's routes."""

    def __init__(self, app: FastAPI) -> None:
        super().__init__(PATH, self._save, methods=["POST"])
        self.app = self._save  # a plain ASGI callable, not a Request -> Response endpoint
        self.router = app.router

    def matches(self, scope: Scope) -> tuple[Match, Scope]:
        if scope.get(_DECLINED):
            return Match.NONE, {}
        return super().matches(scope)

    async def _save(self, scope: Scope, receive: Receive, send: Send) -> None:
        body = await _read(receive)
        if body is None:  # the client went away before it had sent the body: no one to answer
            return
        sent = _ordinary(scope, body)
        if sent is None:
            return await self._by_fastapi(scope, body, send)
        state = scope["app"].state
        clips = AdaptiveClips(getattr(state, "renderer", None), state.registry)
        token = scope["path_params"]["token"]
        reply = await state.db.run_autocommit(
            save_response, token, state.registry.design_of, sent, clips
        )
        content = reply.model_dump_json(by_alias=True).encode()
        headers = [*_JSON_HEADERS, (b"content-length", str(len(content)).encode())]
        await send({"type": "http.response.start", "status": 200, "headers": headers})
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


async def _read(receive: Receive) -> bytes | None:
    chunks = []
    while True:
        message = await receive()
        if message["type"] != "http.request":  # http.disconnect
            return None
        chunks.append(message.get("body", b""))
        if not message.get("more_body", False):
            return b"".join(chunks)


def _ordinary(scope: Scope, body: bytes) -> ResponseCreate | None:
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
        return ResponseCreate.model_validate(parsed)
    except ValidationError:
        return None
