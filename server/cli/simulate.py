"""`perceptlab simulate`: simulated participants through the HTTP API (`planning/bots.py`)."""

from __future__ import annotations

import argparse
from pathlib import Path

from perceptlab.server.cli.common import find_design


def add_simulate(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--url", required=True, help="the server, e.g. http://127.0.0.1:8000")
    parser.add_argument("--experiment", required=True, help="the experiment's slug")
    parser.add_argument("--participants", type=int, default=10)
    parser.add_argument("--concurrency", type=int, default=10)
    parser.add_argument("--think-ms", type=float, default=0, help="mean pause before each answer")
    parser.add_argument("--deadline", type=float, default=600, help="give up after this many s")
    parser.add_argument("--seed", type=int, default=None, help="for reproducible ratings")
    parser.add_argument(
        "--design",
        type=Path,
        help="the design file, whose simulate: model the bots rate from (default: the "
        "experiments folder's design of the slug, if any)",
    )
    parser.add_argument(
        "--realtime", action="store_true", help="wait each clip's length, as a person does"
    )
    parser.set_defaults(run=_simulate)


def _simulate(args: argparse.Namespace) -> int:
    """Print the JSON summary; exit 1 unless every participant completed."""
    import asyncio
    import json

    from perceptlab.server.planning.bots import simulate

    design_file = args.design
    if design_file is None:
        found = find_design(args.experiment)
        design_file = found.path if found else None
    summary = asyncio.run(
        simulate(
            args.url,
            args.experiment,
            args.participants,
            args.concurrency,
            think_ms=args.think_ms,
            deadline_s=args.deadline,
            seed=args.seed,
            design_file=design_file,
            realtime=args.realtime,
        )
    )
    print(json.dumps(summary, indent=1))
    return 0 if summary["completed"] == summary["participants"] else 1
