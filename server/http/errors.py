"""Every error the service answers, in one JSON shape, with its status decided in one place.

The shape is FastAPI's for 422s, so clients handle one format::

    {"detail": [{"loc": ["value"], "msg": "value must be ...", "type": "invalid"}]}

`type` is the refusal's kind (:data:`perceptlab.server.refusal.Kind`); the HTTP status follows
from it (:data:`STATUS`). A 503 and a 429 carry `Retry-After`.

A person gets a page instead: a browser navigating to a page (a GET outside `/api/` that
accepts `text/html`) is shown the same error as an HTML page in the study's language, with the
same status (:func:`person_error`). Programs (the page's own `fetch`, API clients) get JSON.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Sequence

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import HTMLResponse, JSONResponse
from perceptlab.server.http.templating import person_page
from perceptlab.server.refusal import Refusal
from sqlalchemy.exc import DBAPIError
from sqlalchemy.exc import TimeoutError as PoolTimeout
from starlette.exceptions import HTTPException

STATUS: dict[str, int] = {
    "invalid": 422,
    "not_found": 404,
    "conflict": 409,
    "closed": 403,
    "excluded": 403,
    "unauthorized": 401,
    "too_large": 413,
    "rate_limited": 429,
    "unavailable": 503,
    "bad_request": 400,
    "method_not_allowed": 405,
    "http_error": 400,
    "internal": 500,
}
_KIND_OF_STATUS = {
    413: "too_large",
    404: "not_found",
    405: "method_not_allowed",
    400: "bad_request",
}
# Seconds a client waits before retrying when the database is unreachable or the pool is full.
RETRY_AFTER_S = 2

log = logging.getLogger("perceptlab")
# Kinds with a page of their own in the catalog (`problem.KIND.title`); others say "went wrong".
_PAGE_KINDS = {"not_found", "closed", "excluded", "unavailable"}
# Seconds before the page a person sees while the database is away tries again by itself.
PAGE_RETRY_S = 15


def error_body(loc: str | Sequence[str | int], message: str, kind: str) -> dict:
    """The JSON body of every error: `loc` is a field name (dotted) or a path."""
    path = loc.split(".") if isinstance(loc, str) else list(loc)
    return {"detail": [{"loc": path, "msg": message, "type": kind}]}


def error_response(
    loc: str | Sequence[str | int],
    message: str,
    kind: str,
    *,
    retry_after: float | None = None,
    headers: dict[str, str] | None = None,
) -> JSONResponse:
    """The error as a response, its status from :data:`STATUS`."""
    extra = dict(headers or {})
    if retry_after is not None:
        extra.update(retry_after_header(retry_after))
    return JSONResponse(error_body(loc, message, kind), STATUS[kind], headers=extra)


def retry_after_header(seconds: float) -> dict[str, str]:
    """`Retry-After` in whole seconds, at least 1 (a client must not retry at once)."""
    return {"Retry-After": str(max(1, math.ceil(seconds)))}


def wants_page(request: Request) -> bool:
    """Whether a person's browser asked for a page (not a program for data)."""
    if request.method not in ("GET", "HEAD") or request.url.path.startswith("/api/"):
        return False
    return "text/html" in request.headers.get("accept", "")


def person_error(
    request: Request, kind: str, detail: str | None, *, status: int | None = None
) -> HTMLResponse:
    """The error as a page for a person: what happened and what to do, in the study's language
    (`request.state.language`), with the refusal's own words as the detail."""
    page = kind if kind in _PAGE_KINDS else "other"
    texts_of = f"problem.{page}"
    unavailable = kind == "unavailable"
    context = {"kind": kind, "title_key": f"{texts_of}.title", "body_key": f"{texts_of}.body"}
    context["detail"] = detail
    context["refresh"] = PAGE_RETRY_S if unavailable else None
    headers = {"Retry-After": str(PAGE_RETRY_S)} if unavailable else None
    return person_page(
        request, "problem.html", context, status=status or STATUS[kind], headers=headers
    )


async def _refused(request: Request, refusal: Refusal):
    if wants_page(request):
        return person_error(request, refusal.kind, refusal.message)
    return error_response(
        refusal.field, refusal.message, refusal.kind, retry_after=refusal.retry_after
    )


async def _invalid(_request: Request, error: RequestValidationError) -> JSONResponse:
    detail = [
        {"loc": list(item["loc"]), "msg": item["msg"], "type": item["type"]}
        for item in error.errors()
    ]
    return JSONResponse({"detail": detail}, status_code=422)


async def _http(request: Request, error: HTTPException):
    """Starlette's own errors (413 body too large, 404 no route, 405) in the same shape."""
    kind = _KIND_OF_STATUS.get(error.status_code, "http_error")
    if wants_page(request):
        return person_error(request, kind, None, status=error.status_code)
    body = error_body("request", str(error.detail), kind)
    return JSONResponse(body, status_code=error.status_code, headers=error.headers)


async def _database_unavailable(request: Request, error: Exception):
    """The database is down or every connection is busy: a short, retryable 503, never a
    30-second wait or a plain-text 500. Nothing was stored (the transaction did not commit)."""
    log.warning("%s %s: database unavailable: %s", request.method, request.url.path, _cause(error))
    if wants_page(request):
        return person_error(request, "unavailable", None)
    message = "the study server cannot reach its database right now; your answers are kept"
    return error_response("server", message, "unavailable", retry_after=RETRY_AFTER_S)


def _cause(error: Exception) -> str:
    """The error as SQLAlchemy words it (the driver's error, the statement; the parameters are
    hidden by the engine, `store/db.py`), but with only the first line of the driver's message:
    PostgreSQL's DETAIL line repeats a row's values (`Key (token)=(...) already exists`)."""
    text = str(error)
    orig = getattr(error, "orig", None)
    if orig is not None:
        message = str(orig)
        text = text.replace(message, message.strip().split("\n", 1)[0], 1)
    return text


def install_error_handlers(app: FastAPI) -> None:
    app.add_exception_handler(Refusal, _refused)
    app.add_exception_handler(RequestValidationError, _invalid)
    app.add_exception_handler(HTTPException, _http)
    app.add_exception_handler(DBAPIError, _database_unavailable)
    app.add_exception_handler(PoolTimeout, _database_unavailable)
