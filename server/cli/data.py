"""An experiment's data: `perceptlab export`, `participants`, `codes`, `clips publish` and
`delete` (one person's rows erased on their request)."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from perceptlab.server.cli.common import database_session, design_of_slug, write


def add_export(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("slug")
    parser.add_argument(
        "--format",
        choices=["csv", "json", "psych-ds"],
        default="csv",
        help="psych-ds: a Psych-DS dataset in the folder -o DIR",
    )
    parser.add_argument("-o", "--output", type=Path)
    parser.add_argument("--columns", action="store_true", help="list the columns and their meaning")
    parser.add_argument("--include-pilot", action="store_true", help="add the pilot sessions")
    parser.set_defaults(run=_export)


def add_codes(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("slug")
    parser.add_argument("--format", choices=["tsv", "csv", "json"], default="tsv")
    parser.add_argument("-o", "--output", type=Path)
    parser.set_defaults(run=_codes)


def add_clips(parser: argparse.ArgumentParser) -> None:
    commands = parser.add_subparsers(title="clips commands")
    publish = commands.add_parser(
        "publish",
        help="copy an experiment's clips into DIR/SLUG/ under their published (content-hash) "
        "names, to upload to PERCEPTLAB_CLIP_BASE_URL",
    )
    publish.add_argument("slug")
    publish.add_argument("dir", nargs="?", type=Path)
    publish.add_argument(
        "--experiments", type=Path, help="folder of designs (default experiments/)"
    )
    publish.add_argument(
        "--print-map", action="store_true", help="print each design file and its published name"
    )
    publish.set_defaults(run=_clips_publish)


def add_delete(parser: argparse.ArgumentParser) -> None:
    parser.description = (
        "Erase every row of one participant of an experiment, as a person who asks for their "
        "data to be removed is owed. The erasure is logged without personal data."
    )
    parser.add_argument("slug", help="the experiment")
    parser.add_argument(
        "--participant",
        required=True,
        help="the export's participant number, or the id the panel or browser gave "
        "(e.g. prolific:ID or just the panel's ID)",
    )
    parser.set_defaults(run=_delete)


def add_participants(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("slug", help="the experiment")
    parser.add_argument("--format", choices=["csv", "json"], default="csv")
    parser.add_argument("--include-pilot", action="store_true", help="pilot sessions too")
    parser.add_argument("-o", "--output", type=Path, help="write here instead of stdout")
    parser.set_defaults(run=_participants)


def _export(args: argparse.Namespace) -> int:
    from perceptlab.server.data.export import describe, export_rows, to_json
    from perceptlab.server.data.spreadsheet import to_csv

    if args.format == "psych-ds" and not args.columns:
        from perceptlab.server.data.psychds import write_dataset

        if args.output is None:
            raise ValueError("--format psych-ds writes a folder: give it with -o DIR")
        with database_session() as session:
            written = write_dataset(session, args.slug, args.output, args.include_pilot)
        print(f"wrote {len(written)} files of a Psych-DS dataset in {args.output}", file=sys.stderr)
        return 0
    with database_session() as session:
        columns, rows = export_rows(session, args.slug, include_pilot=args.include_pilot)
    if args.columns:
        docs = describe(columns)
        text = "".join(f"{name:<18} {docs[name]}\n" for name in columns)
    else:
        text = to_csv(columns, rows) if args.format == "csv" else to_json(columns, rows)
    write(text, args.output)
    return 0


def _table(columns: list[str], rows: list[dict], fmt: str) -> str:
    """Rows as JSON ``{"columns", "rows"}``, or as CSV (TSV with ``fmt`` tsv) with a header."""
    from perceptlab.server.data.spreadsheet import to_csv

    if fmt == "json":
        return json.dumps({"columns": columns, "rows": rows}, indent=1) + "\n"
    return to_csv(columns, rows, delimiter="\t" if fmt == "tsv" else ",")


def _codes(args: argparse.Namespace) -> int:
    from perceptlab.server.data.codes import completion_codes

    with database_session() as session:
        columns, rows = completion_codes(session, args.slug)
    write(_table(columns, rows, args.format), args.output)
    return 0


def _participants(args: argparse.Namespace) -> int:
    from perceptlab.server.data.export_tables import participants_table

    with database_session() as session:
        table = participants_table(session, args.slug, args.include_pilot)
    write(_table(list(table.columns), table.rows, args.format), args.output, say=False)
    return 0


def _clips_publish(args: argparse.Namespace) -> int:
    """Every clip of every version (the designs folder's and the database's, each version's
    pinned clips from whichever folder still has them), renamed."""
    from perceptlab.server.catalog.clips import Clip, ClipLibrary, design_files, publish
    from perceptlab.server.catalog.pins import pinned_clips
    from perceptlab.server.catalog.registry import stored_designs

    if args.dir is None and not args.print_map:
        raise ValueError("give the folder to write the clips to (DIR), or --print-map")
    loaded = design_of_slug(args.slug, args.experiments)
    designs = [loaded.design]
    library = ClipLibrary(loaded.clip_dir)
    pinned: list[Clip] = []
    try:
        with database_session() as session:
            designs += stored_designs(session, args.slug)
            pinned, gone = pinned_clips(session, args.slug, library)
        if gone:  # the sessions of their versions cannot be served them, from here or a CDN
            print(f"perceptlab: pinned clips found nowhere: {', '.join(gone)}", file=sys.stderr)
    except Exception as error:  # no database yet: the current design's clips are all there is
        print(f"perceptlab: older versions not read from the database: {error}", file=sys.stderr)
    missing = {file for design in designs for file in library.add(design_files(design))}
    missing -= {clip.file for clip in pinned}  # found, with their version's bytes, elsewhere
    if missing:
        raise ValueError(f"clip files not found in {loaded.clip_dir}: {', '.join(sorted(missing))}")
    clips = list({(c.file, c.name): c for c in [*library.clips(), *pinned]}.values())
    if args.print_map:
        for clip in clips:
            print(f"{clip.file}\t{clip.name}")
    if args.dir is not None:
        target = args.dir / args.slug
        copied = publish(clips, target)
        print(
            f"{target}: {len(clips)} clips ({copied} copied); upload {args.dir} so that "
            f"PERCEPTLAB_CLIP_BASE_URL/{args.slug}/NAME serves them",
            file=sys.stderr,
        )
    return 0


def _delete(args: argparse.Namespace) -> int:
    from perceptlab.server.participation.withdrawal import erase, find_to_erase
    from perceptlab.server.refusal import Refusal
    from perceptlab.server.store.db import checkpoint

    with database_session() as session:
        try:
            participant = find_to_erase(session, args.slug, args.participant)
        except Refusal as refusal:
            print(f"perceptlab: {refusal.message}", file=sys.stderr)
            return 1
        counts = erase(session, participant, "request")
        session.commit()
        emptied = checkpoint(session)
    rows = ", ".join(f"{count} {table}" for table, count in counts.items())
    print(f"erased from {args.slug}: {rows}")
    if not emptied:  # a long transaction of the server's kept the WAL from being emptied
        print(
            "perceptlab: SQLite's -wal file may still hold the erased rows until its next "
            "checkpoint (run the command again when the server is quieter)",
            file=sys.stderr,
        )
    return 0
