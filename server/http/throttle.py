"""The participant calls refused a moment ago, refused again before routing; and where the
app keeps its throttles (`install_throttles`).

When a token's call is past its limit (`perceptlab.server.trust.token_limits`), the
process remembers that call (method and path) until its Retry-After. This plain-ASGI middleware
answers it from that memory, with the same 429, before the request is routed, its body parsed
or a database thread taken, after holding it for up to `token_limits.HOLD_S`: a flood from one
token then costs the server a dictionary lookup per request and a few requests a second, and
other participants' saves do not queue behind it (`bench/flood.py`).
"""

from __future__ import annotations

import anyio
from fastapi import FastAPI
from perceptlab.server.http.errors import error_response
from perceptlab.server.http.login_throttle import LoginThrottle
from perceptlab.server.trust.token_limits import TokenLimits, refusal
from starlette.types import ASGIApp, Receive, Scope, Send


def install_throttles(app: FastAPI) -> None:
    """Give the app its `token_limits` (and the middleware that answers from them) and its
    `login_throttle`. Call it before `install_security`, so that the security headers wrap
    this middleware's replies too."""
    app.state.login_throttle = LoginThrottle(app.state.db)
    app.state.token_limits = TokenLimits()
    app.add_middleware(RefusedCalls, limits=app.state.token_limits)


class RefusedCalls:
    def __init__(self, app: ASGIApp, limits: TokenLimits) -> None:
        self.app, self.limits = app, limits

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] == "http":
            wait = self.limits.wait(scope["method"], scope["path"])
            if wait:
                # Held before it is answered: a client that ignores Retry-After then sends one
                # call per `hold_s` and connection, not hundreds a second, and the flood no longer
                # takes the CPU that other participants' saves need. A held call takes no thread
                # and no database connection; a page that honours Retry-After never meets it.
                held = min(wait, self.limits.hold_s)
                await anyio.sleep(held)
                refused = refusal(wait - held)
                reply = error_response(
                    refused.field, refused.message, refused.kind, retry_after=refused.retry_after
                )
                return await reply(scope, receive, send)
        await self.app(scope, receive, send)
