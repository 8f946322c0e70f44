"""Security headers and request limits, one pure-ASGI middleware per concern.

`install_security(app, settings)` adds both. The pages load scripts, styles and clips only from
this server (clips play from blob: URLs made of fetched files), so the Content-Security-Policy
allows nothing else; `frame-ancestors` (and `form-action`, for the MTurk-style form POST back to
the panel) name only the configured panel origins. The headers go on every response, errors
included. (Session starts are rate limited in the start route, in the database, so every worker
and instance shares the limit: `perceptlab.server.trust.limits`. Secrets are kept out of
the logs
by `perceptlab.server.http.logs`.)

Both middlewares are plain ASGI (no BaseHTTPMiddleware): they sit on every request.
"""

from __future__ import annotations

from fastapi import FastAPI
from perceptlab.server.config import Settings
from perceptlab.server.http.errors import error_response
from starlette.exceptions import HTTPException
from starlette.types import ASGIApp, Message, Receive, Scope, Send


def install_security(app: FastAPI, settings: Settings) -> None:
    """Add the request limits and the headers (once)."""
    if getattr(app.state, "security_installed", False):
        return
    headers = security_headers(settings.frame_ancestors)
    app.add_middleware(RequestLimits, max_body=settings.max_body_bytes, headers=headers)
    app.add_middleware(SecurityHeaders, headers=headers)  # outermost: on every response
    app.state.security_installed = True


class SecurityHeaders:
    """Adds the security headers to every response that does not set them itself."""

    def __init__(self, app: ASGIApp, headers: dict[str, str]) -> None:
        self.app = app
        self.raw = [(name.lower().encode(), value.encode()) for name, value in headers.items()]

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            return await self.app(scope, receive, send)

        async def send_with_headers(message: Message) -> None:
            if message["type"] == "http.response.start":
                present = {name.lower() for name, _ in message.get("headers", [])}
                extra = [pair for pair in self.raw if pair[0] not in present]
                message["headers"] = [*message.get("headers", []), *extra]
            await send(message)

        await self.app(scope, receive, send_with_headers)


class RequestLimits:
    """Refuses what no route can want: a NUL in the path, a body over `max_body` bytes.

    A declared Content-Length over the limit is refused before reading; a chunked body is
    counted as it arrives, and the 413 is raised inside the app, whose handler answers it in
    the API's JSON shape.
    """

    def __init__(self, app: ASGIApp, max_body: int, headers: dict[str, str]) -> None:
        self.app, self.max_body, self.headers = app, max_body, headers

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            return await self.app(scope, receive, send)
        if "\x00" in scope["path"]:  # no file or slug has one; the OS would refuse it with a crash
            message = "the path contains a NUL character"
            return await error_response("path", message, "bad_request")(scope, receive, send)
        length = next((v for k, v in scope.get("headers", []) if k == b"content-length"), None)
        if length is not None and (not length.isdigit() or int(length) > self.max_body):
            message = f"request body is larger than {self.max_body} bytes"
            return await error_response("body", message, "too_large")(scope, receive, send)
        await self.app(scope, self._counted(receive), send)

    def _counted(self, receive: Receive) -> Receive:
        received = 0

        async def counted_receive() -> Message:
            nonlocal received
            message = await receive()
            if message["type"] == "http.request":
                received += len(message.get("body", b""))
                if received > self.max_body:
                    raise HTTPException(413, f"request body is larger than {self.max_body} bytes")
            return message

        return counted_receive


def security_headers(frame_ancestors: list[str]) -> dict[str, str]:
    panels = " ".join(origin.rstrip("/") for origin in frame_ancestors)
    ancestors = f"'self' {panels}".strip()
    policy = "; ".join(
        [
            "default-src 'self'",
            "script-src 'self'",
            "style-src 'self'",
            "img-src 'self' data:",
            "media-src 'self' blob:",
            "connect-src 'self'",
            "object-src 'none'",
            "base-uri 'none'",
            f"form-action {ancestors}",
            f"frame-ancestors {ancestors}",
        ]
    )
    return {
        "Content-Security-Policy": policy,
        "X-Content-Type-Options": "nosniff",
        # The page's URL may carry panel ids (PROLIFIC_PID, workerId): never send it elsewhere.
        "Referrer-Policy": "no-referrer",
        "Cross-Origin-Opener-Policy": "same-origin",
        "Permissions-Policy": "camera=(), microphone=(), geolocation=()",
    }
