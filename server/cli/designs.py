"""`perceptlab validate`, `schedule` and `schema`: design files checked, their trials, their
schema."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from perceptlab.server.cli.common import load


def add_validate(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("files", nargs="+", type=Path)
    parser.add_argument("--no-files", action="store_true", help="do not check the clip files")
    parser.set_defaults(run=_validate)


def add_schedule(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("file", type=Path)
    parser.add_argument("--participants", type=int, default=1)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--format", choices=["json", "text"], default="json")
    parser.set_defaults(run=_schedule)


def add_schema(parser: argparse.ArgumentParser) -> None:
    parser.set_defaults(run=_schema)


def _validate(args: argparse.Namespace) -> int:
    from perceptlab.server.design.loading import DesignError

    failed = 0
    for file in args.files:
        try:
            loaded = load(file, check_files=not args.no_files)
        except DesignError as error:
            print(error, file=sys.stderr)
            failed += 1
            continue
        design = loaded.design
        print(f"{file}: ok ({design.slug}: {len(design.stimuli)} stimuli)")
    return 1 if failed else 0


def _schedule(args: argparse.Namespace) -> int:
    from perceptlab.server.design.schedule import between_cells, schedule

    if args.participants < 1:
        raise ValueError("--participants must be at least 1")
    design = load(args.file, check_files=False).design
    cells = between_cells(design)
    participants = []
    for number in range(1, args.participants + 1):
        between = cells[(number - 1) % len(cells)]  # balanced, as the server assigns them
        trials = schedule(design, args.seed + number - 1, between)
        participants.append(
            {"participant": number, "between": between, "trials": [t.to_dict() for t in trials]}
        )
    if args.format == "json":
        print(json.dumps({"participants": participants}, indent=1))
        return 0
    for participant in participants:
        print(f"participant {participant['participant']} {participant['between']}")
        for trial in participant["trials"]:
            flag = " practice" if trial["practice"] else ""
            order = f" {trial['order']}" if trial.get("order") else ""  # a choice trial's
            print(
                f"  {trial['index']:4d} block {trial['block']:2d} {trial['stimulus']}{order}{flag}"
            )
    return 0


def _schema(_args: argparse.Namespace) -> int:
    from perceptlab.server.design.schema import json_schema

    print(json.dumps(json_schema(), indent=1))
    return 0
