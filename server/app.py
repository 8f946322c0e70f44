"""The FastAPI application: participant pages, the participant API and the clips."""

from __future__ import annotations

from pathlib import Path

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from fastapi.staticfiles import StaticFiles
from starlette.exceptions import HTTPException as StarletteHTTPException

from server.config import Settings, get_settings
from server.db import make_engine, make_sessionmaker
from server.errors import ApiError, api_error_handler
from server.migrate import is_current
from server.registry import Registry
from server.routes import admin, api, pages
from server.security import install_security

STATIC = Path(__file__).resolve().parent.parent / "web" / "static"


def create_app(settings: Settings | None = None) -> FastAPI:
    settings = settings or get_settings()
    settings.check_production()
    engine = make_engine(settings.database_url)
    if not is_current(engine):
        raise RuntimeError(
            f"the database {engine.url.render_as_string()} is not up to date: "
            "run 'perceptlab db upgrade' first"
        )
    sessions = make_sessionmaker(engine)
    registry = Registry(sessions)
    registry.load_folder(settings.experiments_dir)

    app = FastAPI(title="perceptlab", version="0.1.0")
    app.state.settings, app.state.sessions, app.state.registry = settings, sessions, registry
    app.add_exception_handler(ApiError, api_error_handler)
    app.add_exception_handler(RequestValidationError, _validation_error)
    app.add_exception_handler(StarletteHTTPException, _http_error)
    install_security(app, settings)
    app.mount("/static", StaticFiles(directory=STATIC), name="static")
    app.include_router(api.router)
    app.include_router(pages.router)
    app.include_router(admin.router)
    return app


async def _http_error(_request: Request, error: StarletteHTTPException) -> JSONResponse:
    """Starlette's own errors (413 body too large, 404 no route, 405) in the API's shape."""
    kind = {413: "too_large", 404: "not_found", 405: "method_not_allowed"}.get(
        error.status_code, "http_error"
    )
    body = {"detail": [{"loc": ["request"], "msg": str(error.detail), "type": kind}]}
    return JSONResponse(body, status_code=error.status_code, headers=error.headers)


async def _validation_error(_request: Request, error: RequestValidationError) -> JSONResponse:
    detail = [
        {"loc": list(item["loc"]), "msg": item["msg"], "type": item["type"]}
        for item in error.errors()
    ]
    return JSONResponse({"detail": detail}, status_code=422)
