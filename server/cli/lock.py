"""`perceptlab lock SLUG`: the preregistration lock (`planning/lock.py`)."""

from __future__ import annotations

import argparse

from perceptlab.server.cli.common import database_session


def add_lock(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("slug")
    parser.add_argument(
        "--check", action="store_true", help="only say whether the design still matches its lock"
    )
    parser.set_defaults(run=_lock)


def _lock(args: argparse.Namespace) -> int:
    """Print the lock's hash; with --check, exit 1 when the design no longer matches it."""
    from perceptlab.server.data.export import iso_utc
    from perceptlab.server.planning.lock import lock, status

    with database_session() as session:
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
