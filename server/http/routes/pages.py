"""HTML pages for participants, and the clips they play."""

from __future__ import annotations

from importlib.resources import files
from typing import Annotated

from fastapi import APIRouter, Request
from fastapi import Path as PathParam
from fastapi.responses import HTMLResponse, Response
from perceptlab.server.catalog.registry import Served
from perceptlab.server.http.clip_response import ClipResponse
from perceptlab.server.http.deps import DbDep, RegistryDep, ServedDep
from perceptlab.server.http.page_config import page_config
from perceptlab.server.http.templating import person_page, templates
from perceptlab.server.messages import Texts
from perceptlab.server.panels.protocols import full_message, panel_name
from perceptlab.server.participation.entry import Entry, entry_problem, recruiting_of
from perceptlab.server.participation.recruiting import State
from perceptlab.server.participation.recruiting_seen import RecruitingSeen
from perceptlab.server.participation.visits import ever_served, visit_state
from perceptlab.server.refusal import Refusal
from perceptlab.server.store.db import Database
from sqlalchemy.exc import DBAPIError
from sqlalchemy.exc import TimeoutError as PoolTimeout

__all__ = ["router", "templates"]
router = APIRouter()
Slug = Annotated[str, PathParam(max_length=64)]


# The page's icon, an SVG (base.html links it); served at the address browsers and other
# clients ask for by themselves too, so no page's visit logs a 404.
FAVICON = files("perceptlab.web").joinpath("static", "favicon.svg").read_bytes()


@router.get("/favicon.ico", include_in_schema=False)
def favicon() -> Response:
    return Response(FAVICON, media_type="image/svg+xml", headers={"Cache-Control": "max-age=86400"})


@router.get("/", response_class=HTMLResponse, include_in_schema=False)
def index(request: Request, registry: RegistryDep) -> HTMLResponse:
    experiments = [registry.get(slug).design for slug in registry.slugs()]
    return templates.TemplateResponse(request, "index.html", {"experiments": experiments})


@router.get("/e/{slug}", response_class=HTMLResponse, include_in_schema=False)
async def experiment(
    request: Request, slug: Slug, registry: RegistryDep, db: DbDep
) -> HTMLResponse:
    """The page, rendered for the version being served; once the participant is known, the page
    switches to their own version's config if it differs (see `page_config`).

    Before that, a person is told on a page of its own when the study is unknown, has ended, is
    full, or when the panel id in the link has already finished it (errors.py renders them).
    When a newcomer cannot start (paused, closed, a panel link without its id: `entry.py`),
    the config says so and the page shows it instead of the consent."""
    served = registry.get(slug)
    if served is None:
        if await db.run(ever_served, slug, urgent=True):
            raise Refusal("closed", "slug", "this study has ended")
        raise Refusal("not_found", "slug", f"there is no study '{slug}' here")
    # Every page about this study speaks its language (errors.py's pages too).
    request.state.language = served.design.language
    request.state.texts = Texts(served.design.language, served.design.texts)
    query = dict(request.query_params)
    if served.design.recruitment != "link" and "pilot" not in query:
        visit = await db.run(visit_state, served, query, urgent=True)
        if visit == "finished":
            return person_page(request, "finished.html")
        if visit == "full":
            raise Refusal("closed", "slug", full_message(served.design))
    seen = request.app.state.recruiting_seen
    entry = entry_problem(served.design, await _recruiting(db, served, seen), query)
    return HTMLResponse(_experiment_page(request, served, entry))


# The pages rendered, by version and entry problem: a page is a function of them alone (the
# templates read nothing of the request), and rendering it is most of what its request costs.
_PAGES: dict[tuple[int, str, str | None], bytes] = {}
_PAGES_MAX = 256  # emptied when full (a miss costs one rendering)


def _experiment_page(request: Request, served: Served, entry: Entry | None) -> bytes:
    key = (served.version_id, served.identity, entry.model_dump_json() if entry else None)
    page = _PAGES.get(key)
    if page is None:
        config = page_config(served.design, served.version_number)
        config.entry = entry
        # The texts are in the page itself; the embedded JSON holds the rest of the config.
        context = {"page": config, "config": config.model_dump(mode="json", exclude={"texts"})}
        context["panel_name"] = panel_name(served.design)
        context["withdrawal"] = served.design.withdrawal
        page = bytes(person_page(request, "experiment.html", context).body)
        if len(_PAGES) >= _PAGES_MAX:
            _PAGES.clear()
        _PAGES[key] = page
    return page


async def _recruiting(db: Database, served: Served, seen: RecruitingSeen) -> State:
    """Whether the study takes newcomers: as another page read it a moment ago
    (`recruiting_seen.py`), or read now. The page of a link study loads while the database is
    away: it is then taken as open (a start says what is wrong once the database is back)."""
    state = seen.get(served.experiment_id)
    if state is not None:
        return state
    try:
        state = await db.run_autocommit(recruiting_of, served, urgent=True)
    except (DBAPIError, PoolTimeout):
        if served.design.recruitment != "link":
            raise
        return "open"
    except Refusal as refusal:  # the server is busy (`Database.run`)
        if refusal.kind != "unavailable" or served.design.recruitment != "link":
            raise
        return "open"
    seen.put(served.experiment_id, state)
    return state


@router.api_route("/e/{slug}/clips/{name}", methods=["GET", "HEAD"], include_in_schema=False)
def clip(
    request: Request, served: ServedDep, name: Annotated[str, PathParam(max_length=80)]
) -> Response:
    """A clip a design names, by its content-addressed name (`catalog/clips.py`): cached for
    good, with an ETag (304 on a match); HEAD and range requests work."""
    found = served.clips.find(name)
    if found is None:
        raise Refusal("not_found", "file", f"no clip '{name}' in this experiment")
    if found.matches(request.headers.get("if-none-match")):
        return Response(status_code=304, headers=found.headers)
    return ClipResponse(found.path, headers=found.headers)
