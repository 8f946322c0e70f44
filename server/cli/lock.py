"""`perceptlab lock SLUG`: the preregistration lock (`planning/lock.py`)."""

from __future__ import annotations

import argparse


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("slug")
    parser.add_argument(
        "--check", action="store_true", help="only say whether the design still matches its lock"
    )


def run(args: argparse.Namespace) -> int:
    """Print the lock's hash; with --check, exit 1 when the design no longer matches it."""
    from perceptlab.server.config import get_settings
    from perceptlab.server.data.export import iso_utc
    from perceptlab.server.planning.lock import lock, status
    from perceptlab.server.store.db import make_engine, make_sessionmaker

    with make_sessionmaker(make_engine(get_settings().database_url))() as session:
        if args.check:
            state = status(session, args.slug)
            print(state["message"])
            return 0 if state["matches"] else 1
        entry = lock(session, args.slug)
        print(
            f"{args.slug}: locked version {entry.version_number} at {iso_utc(entry.locked_at)}\n"
            f"sha256 {entry.sha256}"
        )
    return 0
