"""`perceptlab serve`: the web service over every design in a folder."""

from __future__ import annotations

import argparse
from pathlib import Path

from perceptlab.server.cli.common import settings

# Seconds a worker of `--workers N` may take to answer the supervisor's health check before it
# is killed and replaced. uvicorn's own 5 s is missed by a healthy worker on a loaded machine
# (its answering thread waits for the interpreter while requests run), and every kill cuts the
# requests the worker was serving.
WORKER_HEALTHCHECK_S = 30


def add_serve(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--host", default="127.0.0.1")
    parser.add_argument("--port", type=int, default=8000)
    parser.add_argument("--experiments", type=Path, help="folder of designs (default experiments/)")
    parser.add_argument("--workers", type=int, default=1)
    parser.add_argument(
        "--timeout-worker-healthcheck",
        type=int,
        default=WORKER_HEALTHCHECK_S,
        metavar="SECONDS",
        help="with --workers N: how long a worker may take to answer the health check before "
        f"it is restarted (default {WORKER_HEALTHCHECK_S})",
    )
    parser.add_argument(
        "--forwarded-allow-ips",
        default=None,
        help="addresses of the reverse proxies whose X-Forwarded-For/-Proto to trust, comma-"
        "separated, or '*' when only the proxy can reach the app (default: 127.0.0.1, or "
        "$FORWARDED_ALLOW_IPS); the participant's address then comes from the proxy",
    )
    parser.add_argument(
        "--access-log", action="store_true", help="log every request (secrets are redacted)"
    )
    parser.set_defaults(run=_serve)


def _serve(args: argparse.Namespace) -> int:
    import os

    import uvicorn
    from perceptlab.server.config import get_settings

    if args.experiments is not None:
        os.environ["PERCEPTLAB_EXPERIMENTS_DIR"] = str(args.experiments)
        get_settings.cache_clear()
    from perceptlab.server.http.app import create_app
    from perceptlab.server.http.logs import log_config

    generated = settings().admin_token is None and settings().environment == "development"
    if generated:  # the dashboard works out of the box on a laptop, and its login lasts restarts
        token = development_token(settings().database_url)
        if token is not None:
            os.environ["PERCEPTLAB_ADMIN_TOKEN"] = token
            get_settings.cache_clear()
    # Fails early, with a clear message, on an out-of-date database. The designs it cannot
    # serve are listed below, after what a newcomer came for: the URLs.
    app = create_app(log_problems=False)
    base = f"http://{args.host}:{args.port}"
    for slug in app.state.registry.slugs():
        print(f"Participant URL: {base}/e/{slug}", flush=True)
    print(f"Dashboard: {base}/admin/login", flush=True)
    if generated:  # shown once, on the terminal of whoever started the server
        print(
            f"Admin token (development, kept across restarts): {settings().admin_token}",
            flush=True,
        )
    problems = app.state.registry.problems
    if problems:
        folder = settings().experiments_dir
        print(
            f"Not served ({len(problems)}; `perceptlab validate {folder}/SLUG.yaml` says why "
            "in full):",
            flush=True,
        )
        for problem in problems:
            print(f"  {problem}", flush=True)
    options = {
        "host": args.host,
        "port": args.port,
        "log_config": log_config(),
        "access_log": args.access_log or args.workers > 1,
        "proxy_headers": True,
        "forwarded_allow_ips": args.forwarded_allow_ips,  # None: uvicorn's default (loopback)
        "timeout_worker_healthcheck": args.timeout_worker_healthcheck,
    }
    if args.workers > 1:  # each worker builds its own app from the same settings
        uvicorn.run("perceptlab.server.http.asgi:app", workers=args.workers, **options)
    else:
        uvicorn.run(app, **options)
    return 0


def development_token(database_url: str) -> str | None:
    """`perceptlab serve`'s admin token in development (`installation.development_admin_token`);
    None while the database is not migrated (the app then refuses to start, saying so)."""
    from perceptlab.server.participation.installation import development_admin_token
    from perceptlab.server.store.db import make_engine, make_sessionmaker
    from perceptlab.server.store.migrate import is_current

    engine = make_engine(database_url)
    try:
        if not is_current(engine):
            return None
        with make_sessionmaker(engine)() as session:
            return development_admin_token(session)
    finally:
        engine.dispose()
