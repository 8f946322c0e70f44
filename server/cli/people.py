"""`perceptlab delete SLUG --participant ID`: erase one person's rows on their request.
`perceptlab participants SLUG`: the participants table (one row per participant, one column
per questionnaire item)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path


def register(commands) -> None:
    delete = commands.add_parser(
        "delete",
        help="erase one participant's rows (responses, events, answers, trials, the session)",
        description="Erase every row of one participant of an experiment, as a person who asks "
        "for their data to be removed is owed. The erasure is logged without personal data.",
    )
    delete.add_argument("slug", help="the experiment")
    delete.add_argument(
        "--participant",
        required=True,
        help="the export's participant number, or the id the panel or browser gave "
        "(e.g. prolific:ID or just the panel's ID)",
    )
    delete.set_defaults(run=run)

    table = commands.add_parser(
        "participants",
        help="the participants table: one row per participant (session, between cell, "
        "calibration, device, panel ids), one column per question (as in the Psych-DS export)",
    )
    table.add_argument("slug", help="the experiment")
    table.add_argument("--format", choices=["csv", "json"], default="csv")
    table.add_argument("--include-pilot", action="store_true", help="pilot sessions too")
    table.add_argument("-o", "--output", type=Path, help="write here instead of stdout")
    table.set_defaults(run=participants)


def participants(args: argparse.Namespace) -> int:
    import csv
    import io
    import json

    from perceptlab.server.config import get_settings
    from perceptlab.server.data.export_tables import participants_table
    from perceptlab.server.store.db import make_engine, make_sessionmaker

    with make_sessionmaker(make_engine(get_settings().database_url))() as session:
        table = participants_table(session, args.slug, args.include_pilot)
    columns, rows = list(table.columns), table.rows
    if args.format == "json":
        text = json.dumps({"columns": columns, "rows": rows}, indent=1) + "\n"
    else:
        out = io.StringIO()
        writer = csv.DictWriter(out, columns, lineterminator="\n")
        writer.writeheader()
        writer.writerows(rows)
        text = out.getvalue()
    if args.output:
        args.output.write_text(text, encoding="utf-8")
    else:
        sys.stdout.write(text)
    return 0


def run(args: argparse.Namespace) -> int:
    from perceptlab.server.config import get_settings
    from perceptlab.server.participation.withdrawal import erase, find_to_erase
    from perceptlab.server.refusal import Refusal
    from perceptlab.server.store.db import make_engine, make_sessionmaker

    with make_sessionmaker(make_engine(get_settings().database_url))() as session:
        try:
            participant = find_to_erase(session, args.slug, args.participant)
        except Refusal as refusal:
            print(f"perceptlab: {refusal.message}", file=sys.stderr)
            return 1
        counts = erase(session, participant, "request")
        session.commit()
    rows = ", ".join(f"{count} {table}" for table, count in counts.items())
    print(f"erased from {args.slug}: {rows}")
    return 0
