"""`perceptlab bundle SLUG -o DIR` (or `-o FILE.zip`): the replication bundle
(`perceptlab.server.data.bundle`): data as Psych-DS, every design version, the clip manifest,
the preregistration lock, the exclusions, the report and an R script that reproduces it."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from perceptlab.server.cli.common import database_session


def add_bundle(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("slug")
    parser.add_argument(
        "-o",
        "--output",
        type=Path,
        required=True,
        help="the folder to write (created), or a FILE.zip",
    )
    parser.add_argument(
        "--with-clips",
        action="store_true",
        help="copy the clips too (found by their pinned content), under their published names",
    )
    parser.add_argument(
        "--with-panel-ids",
        action="store_true",
        help="keep the panel's ids (client_id and the recruitment's URL parameters; left out "
        "by default)",
    )
    parser.add_argument(
        "--include-pilot", action="store_true", help="pilot participants too (data and report)"
    )
    parser.set_defaults(run=_bundle)


def _bundle(args: argparse.Namespace) -> int:
    from perceptlab.server.data.bundle import collect, write_bundle

    out: Path = args.output
    if out.suffix.lower() != ".zip" and out.exists() and any(out.iterdir()):
        raise ValueError(f"-o: {out} exists and is not empty; give a new folder or a .zip")
    with database_session() as session:
        bundle = collect(
            session,
            args.slug,
            include_pilot=args.include_pilot,
            with_panel_ids=args.with_panel_ids,
            with_clips=args.with_clips,
        )
    if bundle.missing_clips:
        names = ", ".join(bundle.missing_clips)
        print(f"perceptlab: pinned clips found nowhere (not bundled): {names}", file=sys.stderr)
    print(f"... analysing {args.slug} for the report", file=sys.stderr, flush=True)
    write_bundle(bundle, out)
    print(f"wrote {out}", file=sys.stderr)
    return 0
