"""`perceptlab db upgrade`: the database at the newest migration."""

from __future__ import annotations

import argparse

from perceptlab.server.cli.common import settings, shown_url


def add_db(parser: argparse.ArgumentParser) -> None:
    commands = parser.add_subparsers(title="db commands")
    upgrade = commands.add_parser("upgrade", help="apply the migrations")
    upgrade.set_defaults(run=_db_upgrade)


def _db_upgrade(_args: argparse.Namespace) -> int:
    from perceptlab.server.store.migrate import upgrade

    url = settings().database_url
    upgrade(url)
    print(f"database at the newest migration: {shown_url(url)}")
    return 0
