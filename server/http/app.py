"""The FastAPI application: participant pages, the participant API and the clips."""

from __future__ import annotations

from collections.abc import AsyncIterator
from contextlib import asynccontextmanager

import anyio.to_thread
from fastapi import FastAPI
from fastapi.staticfiles import StaticFiles
from perceptlab.server.catalog.adaptive_clips import AdaptiveClips
from perceptlab.server.catalog.registry import Registry
from perceptlab.server.catalog.rendering import Renderer
from perceptlab.server.config import Settings, get_settings
from perceptlab.server.http.design_watch import watching
from perceptlab.server.http.errors import install_error_handlers
from perceptlab.server.http.logs import redact_logs
from perceptlab.server.http.routes import admin, api, pages, people
from perceptlab.server.http.save_route import install_save_route
from perceptlab.server.http.security import install_security
from perceptlab.server.http.throttle import install_throttles
from perceptlab.server.participation.recruiting_seen import RecruitingSeen
from perceptlab.server.store.db import Database, make_engine
from perceptlab.server.store.migrate import is_current

from perceptlab import __version__


@asynccontextmanager
async def lifespan(app: FastAPI) -> AsyncIterator[None]:
    """The design watcher runs and ``app.state.renderer`` renders clips while the app serves."""
    app.state.renderer = Renderer(app.state.settings.render_workers)
    registry = app.state.registry
    if any((s := registry.get(slug)) and s.design.adaptive for slug in registry.slugs()):
        app.state.renderer.start()  # loading takes seconds: not in the first participant's wait
    AdaptiveClips(app.state.renderer, registry).order_starts()  # the first trials' clips
    try:
        async with watching(app):
            yield
    finally:
        await anyio.to_thread.run_sync(app.state.renderer.close)


def create_app(settings: Settings | None = None, *, log_problems: bool = True) -> FastAPI:
    """The app over every design of the settings' folder; the designs it cannot serve are logged
    (or, with `log_problems=False`, only kept in ``app.state.registry.problems``)."""
    settings = settings or get_settings()
    settings.check_production()
    engine = make_engine(settings.database_url, pool_size=settings.db_threads)
    if not is_current(engine):
        raise RuntimeError(
            f"the database {engine.url.render_as_string()} is not up to date: "
            "run 'perceptlab db upgrade' first"
        )
    db = Database(engine, settings.db_threads, settings.db_queue)
    registry = Registry(db.sessions)
    registry.load_folder(settings.experiments_dir, log_problems=log_problems)

    app = FastAPI(title="perceptlab", version=__version__, lifespan=lifespan)
    app.state.settings, app.state.db, app.state.registry = settings, db, registry
    app.state.recruiting_seen = RecruitingSeen()  # the state pages read a moment ago
    install_error_handlers(app)
    install_throttles(app)
    install_security(app, settings)
    redact_logs()
    app.mount("/static", StaticFiles(packages=[("perceptlab.web", "static")]), name="static")
    app.include_router(api.router)
    app.include_router(people.router)
    app.include_router(pages.router)
    app.include_router(admin.router)
    install_save_route(app)  # in front of the API's save route (`save_route.py`)
    return app
