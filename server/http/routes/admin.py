"""The experimenter dashboard and data downloads, behind the admin token.

A program sends `Authorization: Bearer TOKEN`. A browser logs in once with a form (POST, so the
token is in no URL, history or log) and gets a session cookie: an expiry signed with the token
(HMAC-SHA256), never the token itself. It lapses after `SESSION_HOURS`, dies when the token is
changed, is HttpOnly and SameSite=Strict, and Secure when the page was served over HTTPS (behind
a proxy: when the proxy says so in X-Forwarded-Proto and is trusted, see `serve
--forwarded-allow-ips`). Wrong tokens, in the form or as a Bearer, are throttled per address
(`perceptlab.server.http.login_throttle`).

A POST that changes something (a decision, recruiting, a reload) from a browser must also carry
the page's CSRF token (form field `csrf` or header `X-CSRF-Token`): an HMAC of the session
cookie under the admin token, so only a page this server rendered for that login has it. (The
SameSite=Strict cookie already stays off cross-site requests; the token does not rely on it.)
A program's Bearer token needs none: no browser sends it by itself.
"""

from __future__ import annotations

import hashlib
import hmac
import time
from dataclasses import asdict
from urllib.parse import parse_qs

import anyio.to_thread
from fastapi import APIRouter, Depends, Request
from fastapi.responses import HTMLResponse, JSONResponse, RedirectResponse, Response
from perceptlab.server.data.export import export_rows, to_json
from perceptlab.server.data.spreadsheet import to_csv
from perceptlab.server.http.deps import DbDep, RegistryDep, ServedDep
from perceptlab.server.http.errors import retry_after_header
from perceptlab.server.http.routes.pages import templates
from perceptlab.server.participation.recruiting import set_recruiting
from perceptlab.server.refusal import Refusal
from perceptlab.server.review.dashboard import summaries, summary
from perceptlab.server.review.decisions import decide
from perceptlab.server.review.exclusions import screened_data
from perceptlab.server.review.roster import roster
from perceptlab.server.schemas import unstorable

COOKIE = "perceptlab_admin"
SESSION_HOURS = 12
router = APIRouter(prefix="/admin", include_in_schema=False)


def _same(offered: str, expected: str) -> bool:
    return hmac.compare_digest(offered.encode(), expected.encode())


def _signature(token: str, expires: int) -> str:
    return hmac.new(token.encode(), f"admin-session|{expires}".encode(), hashlib.sha256).hexdigest()


def session_cookie(token: str, now: float | None = None) -> str:
    """`EXPIRES.SIGNATURE`: an expiry (Unix seconds) signed with the admin token."""
    expires = int((time.time() if now is None else now) + SESSION_HOURS * 3600)
    return f"{expires}.{_signature(token, expires)}"


def _valid_cookie(token: str, cookie: str, now: float | None = None) -> bool:
    expires, _, signature = cookie.partition(".")
    if not expires.isdigit() or int(expires) < (time.time() if now is None else now):
        return False
    return _same(signature, _signature(token, int(expires)))


def csrf_token(token: str, cookie: str) -> str:
    return hmac.new(token.encode(), f"admin-csrf|{cookie}".encode(), hashlib.sha256).hexdigest()


def _by_bearer(request: Request, token: str | None) -> bool:
    header = request.headers.get("authorization", "")
    return bool(token) and header.startswith("Bearer ") and _same(header[7:], token)


def _address(request: Request) -> str:
    return request.client.host if request.client else ""


async def require_admin(request: Request) -> None:
    """The admin token as a Bearer, or a valid session cookie. A Bearer token is throttled per
    address (`login_throttle.py`): past the limit even the right one is refused for a while."""
    token = request.app.state.settings.admin_token
    throttle = request.app.state.login_throttle
    offered = request.headers.get("authorization", "").startswith("Bearer ")
    if offered:
        throttle.check(_address(request))
        if _by_bearer(request, token):
            return
    cookie = request.cookies.get(COOKIE)
    if token and cookie and _valid_cookie(token, cookie):
        return
    if offered:
        await throttle.failed(_address(request))
    raise Refusal(
        "unauthorized", "token", "the admin token is missing or wrong, or the login expired"
    )


async def form_fields(request: Request) -> dict[str, str]:
    """An action's form (urlencoded), its first value per name; `{}` for another body."""
    if not request.headers.get("content-type", "").startswith("application/x-www-form"):
        return {}
    try:
        fields = parse_qs((await request.body()).decode("utf-8", "replace"), max_num_fields=10)
    except ValueError:
        raise Refusal("invalid", "body", "too many form fields") from None
    return {name: values[0] for name, values in fields.items()}


async def require_admin_action(request: Request) -> None:
    """The admin, and from a browser a page of this server: the CSRF token must match."""
    await require_admin(request)
    token = request.app.state.settings.admin_token
    if _by_bearer(request, token):
        return
    offered = request.headers.get("x-csrf-token") or (await form_fields(request)).get("csrf", "")
    if not offered or not _same(offered, csrf_token(token, request.cookies[COOKIE])):
        raise Refusal("unauthorized", "csrf", "this action must come from the dashboard's page")


Admin = Depends(require_admin)
AdminAction = Depends(require_admin_action)


@router.get("/login", response_class=HTMLResponse)
def login_form(request: Request) -> HTMLResponse:
    return templates.TemplateResponse(request, "admin_login.html", {})


@router.post("/login")
async def login(request: Request) -> Response:
    """The login form's POST (application/x-www-form-urlencoded, field `token`); wrong tokens
    are throttled per address (`login_throttle.py`)."""
    fields = parse_qs((await request.body()).decode("utf-8", "replace"), max_num_fields=5)
    offered = (fields.get("token") or [""])[0]
    token = request.app.state.settings.admin_token
    throttle = request.app.state.login_throttle
    try:
        throttle.check(_address(request))
        if not token or not offered or not _same(offered, token):
            await throttle.failed(_address(request))
            return templates.TemplateResponse(
                request,
                "admin_login.html",
                {"error": "That is not the admin token."},
                status_code=401,
            )
    except Refusal as refused:
        return templates.TemplateResponse(
            request,
            "admin_login.html",
            {"error": refused.message[:1].upper() + refused.message[1:] + "."},
            status_code=429,
            headers=retry_after_header(refused.retry_after or 1),
        )
    reply = RedirectResponse("/admin", status_code=303)
    reply.set_cookie(
        COOKIE,
        session_cookie(token),
        max_age=SESSION_HOURS * 3600,
        httponly=True,
        samesite="strict",
        secure=request.url.scheme == "https",
        path="/admin",
    )
    return reply


@router.get("", response_class=HTMLResponse, dependencies=[Admin])
async def dashboard(request: Request, db: DbDep, registry: RegistryDep) -> HTMLResponse:
    cookie = request.cookies.get(COOKIE)
    context = {
        "experiments": await db.run(summaries, registry),
        "problems": registry.problems,
        "csrf": csrf_token(request.app.state.settings.admin_token, cookie) if cookie else "",
    }
    return templates.TemplateResponse(request, "admin.html", context)


@router.get("/e/{slug}/participants", dependencies=[Admin])
async def participants(
    served: ServedDep, db: DbDep, registry: RegistryDep, since: str | None = None
) -> dict:
    """One row per participant (`roster.py`); only the stamp while `since` is still current."""
    return await db.run(roster, registry, served.design.slug, since)


@router.get("/e/{slug}/participants/{number}", response_class=HTMLResponse, dependencies=[Admin])
async def participant_page(
    request: Request, served: ServedDep, db: DbDep, number: int
) -> HTMLResponse:
    """One participant's ratings by condition, response times and flags (`participant_view.py`)."""
    from perceptlab.analysis.report.plots import ratings_plot
    from perceptlab.server.planning.reports import scale_range
    from perceptlab.server.review.participant_view import participant_view

    slug = served.design.slug
    try:
        view = await db.run(participant_view, slug, number)
    except ValueError as error:
        raise Refusal("not_found", "participant", str(error).partition(": ")[2]) from None
    bounds = scale_range(view.design, "response")
    plot = (
        ratings_plot(view.by_condition, "answer", bounds, view.condition)
        if view.by_condition
        else None
    )
    context = {"view": view, "plot": plot, "scale_range": bounds, "slug": slug}
    return templates.TemplateResponse(
        request, "admin_participant.html", {**context, "title": served.design.title}
    )


@router.post("/e/{slug}/decisions", dependencies=[AdminAction])
async def decision(request: Request, served: ServedDep, db: DbDep) -> Response:
    """Include or exclude a participant (`participant`, `decision`, `reason`), or `clear`."""
    fields = await _action_fields(request)
    number = fields.get("participant", "")
    if not number.isdigit():
        raise Refusal("invalid", "participant", "give the participant's number")
    choice, reason = fields.get("decision", ""), fields.get("reason", "")
    await db.run(_committed(decide), served.design.slug, int(number), choice, reason)
    return _done(request, served.design.slug, {"participant": int(number), "decision": choice})


@router.post("/e/{slug}/recruiting", dependencies=[AdminAction])
async def recruiting(request: Request, served: ServedDep, db: DbDep) -> Response:
    """`action`: pause, resume or close the recruiting of new participants."""
    action = (await _action_fields(request)).get("action", "")
    state = await db.run(_committed(set_recruiting), served.design.slug, action)
    request.app.state.recruiting_seen.put(served.experiment_id, state)  # its pages: at once
    return _done(request, served.design.slug, {"recruiting": state})


@router.post("/reload", dependencies=[AdminAction])
async def reload(request: Request, registry: RegistryDep) -> Response:
    """Read the designs folder again (as the watcher does on every change)."""
    changed = await anyio.to_thread.run_sync(registry.reload)
    return _done(request, None, {"changed": changed, "problems": registry.problems})


async def _action_fields(request: Request) -> dict[str, str]:
    if request.headers.get("content-type", "").startswith("application/json"):
        try:
            body = await request.json()
        except ValueError:
            raise Refusal("invalid", "body", "the body is not valid JSON") from None
        fields = {k: str(v) for k, v in body.items()} if isinstance(body, dict) else {}
    else:
        fields = await form_fields(request)
    for name, value in fields.items():  # e.g. a decision's reason, stored as it is
        problem = unstorable(value, name)
        if problem:
            raise Refusal("invalid", name if unstorable(name, "") is None else "body", problem)
    return fields


def _committed(work):
    """`work(session, ...)` committed; its ValueError ("field: message") is a refusal."""

    def run(session, *args):
        try:
            result = work(session, *args)
        except ValueError as error:
            field, _, message = str(error).partition(": ")
            raise Refusal("invalid", field, message or field) from None
        session.commit()
        return result

    return run


def _done(request: Request, slug: str | None, reply: dict) -> Response:
    """A form's POST goes back to the dashboard (303); a program or the page's script gets JSON."""
    if "application/json" in request.headers.get("accept", "") or _by_bearer(
        request, request.app.state.settings.admin_token
    ):
        return JSONResponse(reply)
    return RedirectResponse("/admin" + (f"#experiment-{slug}" if slug else ""), status_code=303)


@router.get("/api/experiments", dependencies=[Admin])
async def experiments(db: DbDep, registry: RegistryDep) -> list[dict]:
    return [asdict(item) for item in await db.run(summaries, registry)]


@router.get("/e/{slug}/export.{fmt}", dependencies=[Admin])
async def export(served: ServedDep, db: DbDep, fmt: str, include_pilot: bool = False) -> Response:
    """The tidy export; pilot sessions only with `?include_pilot=true`."""
    if fmt not in ("csv", "json"):
        raise Refusal("not_found", "format", "export as .csv or .json")
    columns, rows = await db.run(_export_rows, served.design.slug, include_pilot)
    if fmt == "csv":
        body, media = to_csv(columns, rows), "text/csv"
    else:
        body, media = to_json(columns, rows), "application/json"
    return Response(body, media_type=media, headers=_attachment(f"{served.design.slug}.{fmt}"))


def _export_rows(session, slug: str, include_pilot: bool):
    return export_rows(session, slug, include_pilot=include_pilot)


def _screened(session, slug: str, include_pilot: bool):
    return screened_data(session, slug, include_pilot=include_pilot)


@router.get("/report.css", dependencies=[Admin])
def report_css() -> Response:
    """The report's style sheet: the app's CSP (style-src 'self') blocks inline styles."""
    from perceptlab.analysis.report.html import stylesheet_text

    return Response(stylesheet_text(), media_type="text/css")


@router.get("/e/{slug}/report", response_class=HTMLResponse, dependencies=[Admin])
async def report(served: ServedDep, db: DbDep, include_pilot: bool = False) -> HTMLResponse:
    """The analysis the design declares, on the responses its exclusion rules and the
    experimenter's decisions keep (pilot sessions too with `?include_pilot=true`)."""
    from perceptlab.server.planning import reports

    design = served.design
    if design.trial == "choice":  # pairs and procedures: the choice report
        return await _choice_report(design, db, include_pilot)
    if design.analysis is None:
        raise Refusal("not_found", "analysis", "this design declares no analysis section")
    declared = await db.run(reports.declared, design.slug, include_pilot, design)
    try:  # the statistics and figures in a thread, holding no connection
        page = await anyio.to_thread.run_sync(reports.html, declared, "/admin/report.css")
    except ValueError as error:
        raise Refusal("conflict", "analysis", f"cannot analyse yet: {error}") from None
    return HTMLResponse(page)


async def _choice_report(design, db: DbDep, include_pilot: bool) -> HTMLResponse:
    from perceptlab.server.planning.choice_analysis import report_html

    screened = await db.run(_screened, design.slug, include_pilot)
    if screened.data.empty:
        raise Refusal("conflict", "analysis", "cannot analyse yet: no responses")

    def analysed() -> str:  # the estimates and figures in a thread, holding no connection
        return report_html(design, screened.data, stylesheet="/admin/report.css")

    try:
        return HTMLResponse(await anyio.to_thread.run_sync(analysed))
    except ValueError as error:
        raise Refusal("conflict", "analysis", f"cannot analyse yet: {error}") from None


def _attachment(name: str) -> dict[str, str]:
    return {"Content-Disposition": f'attachment; filename="{name}"'}


@router.get("/e/{slug}/methods.md", dependencies=[Admin])
async def methods(served: ServedDep, db: DbDep, include_pilot: bool = False) -> Response:
    """The Method and Results text (`perceptlab methods SLUG`), Markdown to download."""
    from perceptlab.server.data.methods import analysed, gathered, written

    facts = await db.run(gathered, served.design.slug, include_pilot)
    try:  # the report's statistics in a thread, holding no connection
        text = await anyio.to_thread.run_sync(lambda: written(facts, analysed(facts)))
    except ValueError as error:
        raise Refusal("conflict", "analysis", f"cannot analyse yet: {error}") from None
    name = f"{served.design.slug}-methods.md"
    return Response(text, media_type="text/markdown; charset=utf-8", headers=_attachment(name))


@router.get("/e/{slug}/bundle.zip", dependencies=[Admin])
async def bundle(served: ServedDep, db: DbDep, include_pilot: bool = False) -> Response:
    """The replication bundle (`perceptlab bundle SLUG -o SLUG.zip`): data, designs, clip
    hashes, lock, exclusions, report and analysis.R, as one .zip."""
    from perceptlab.server.data.bundle import bundle_zip_bytes, collect

    slug = served.design.slug
    try:
        collected = await db.run(
            lambda session: collect(session, slug, include_pilot=include_pilot)
        )
        body = await anyio.to_thread.run_sync(bundle_zip_bytes, collected)
    except ValueError as error:
        raise Refusal("conflict", "bundle", f"cannot bundle yet: {error}") from None
    return Response(body, media_type="application/zip", headers=_attachment(f"{slug}-bundle.zip"))


@router.get("/e/{slug}", dependencies=[Admin])
async def one(served: ServedDep, db: DbDep, registry: RegistryDep) -> dict:
    return asdict(await db.run(summary, registry, served.design.slug))
