"""Running a study: `perceptlab pilot-url` and `perceptlab recruiting`."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from perceptlab.server.cli.common import database_session, design_of_slug


def add_pilot_url(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("slug")
    parser.add_argument(
        "--url", default="http://127.0.0.1:8000", help="the public base URL, e.g. https://lab.org"
    )
    parser.add_argument("--experiments", type=Path, help="folder of designs (default experiments/)")
    parser.set_defaults(run=_pilot_url)


def add_recruiting(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("action", choices=["pause", "resume", "close", "status"])
    parser.add_argument("slug")
    parser.set_defaults(run=_recruiting)


def _pilot_url(args: argparse.Namespace) -> int:
    from perceptlab.server.review.dashboard import pilot_url

    if not args.url.startswith(("https://", "http://")):
        raise ValueError("--url must start with https:// or http://")
    design = design_of_slug(args.slug, args.experiments).design
    print(pilot_url(design.slug, args.url))
    return 0


def _recruiting(args: argparse.Namespace) -> int:
    from perceptlab.server.participation.recruiting import set_recruiting
    from perceptlab.server.store.models import Experiment
    from sqlalchemy import select

    with database_session() as session:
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
