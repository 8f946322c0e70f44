"""`perceptlab pilot-url` and `perceptlab recruiting`: running a study from the command line.

`add_parsers` is all `cli.py` calls; what the commands do is imported when one runs, so
`perceptlab --help` stays instant.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path


def add_parsers(commands) -> None:
    pilot = commands.add_parser(
        "pilot-url",
        help="print the link of a pilot session (counted in no quota, cell balance, export or "
        "analysis)",
    )
    pilot.add_argument("slug")
    pilot.add_argument(
        "--url", default="http://127.0.0.1:8000", help="the public base URL, e.g. https://lab.org"
    )
    pilot.add_argument("--experiments", type=Path, help="folder of designs (default experiments/)")
    pilot.set_defaults(run=_pilot_url)

    recruiting = commands.add_parser(
        "recruiting",
        help="pause, resume or close recruiting (new participants are turned away; started "
        "sessions may finish), or show its state",
    )
    recruiting.add_argument("action", choices=["pause", "resume", "close", "status"])
    recruiting.add_argument("slug")
    recruiting.set_defaults(run=_recruiting)


def _pilot_url(args: argparse.Namespace) -> int:
    from perceptlab.server.config import get_settings
    from perceptlab.server.design.loading import DesignError, load_design
    from perceptlab.server.review.dashboard import pilot_url

    if not args.url.startswith(("https://", "http://")):
        raise ValueError("--url must start with https:// or http://")
    folder = args.experiments or get_settings().experiments_dir
    for path in sorted(folder.glob("*.yaml")):
        try:
            design = load_design(path, check_files=False).design
        except DesignError:
            continue
        if design.slug == args.slug:
            print(pilot_url(design.slug, args.url))
            return 0
    raise ValueError(f"slug: no design with slug '{args.slug}' in {folder}")


def _recruiting(args: argparse.Namespace) -> int:
    from perceptlab.server.config import get_settings
    from perceptlab.server.participation.recruiting import set_recruiting
    from perceptlab.server.store.db import make_engine, make_sessionmaker
    from perceptlab.server.store.models import Experiment
    from sqlalchemy import select

    with make_sessionmaker(make_engine(get_settings().database_url))() as session:
        if args.action == "status":
            state = session.scalar(
                select(Experiment.recruiting).where(Experiment.slug == args.slug)
            )
            if state is None:
                raise ValueError(f"slug: no experiment '{args.slug}' in the database")
        else:
            state = set_recruiting(session, args.slug, args.action)
            session.commit()
    print(f"{args.slug}: recruiting {state}")
    if state != "open" and args.action != "status":
        print(
            "new participants are turned away; sessions already started may finish", file=sys.stderr
        )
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
