"""`perceptlab power DESIGN.yaml --participants 20,40,60 --runs 500 [--plot FILE.png]`."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from perceptlab.server.cli.common import load


def add_power(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("file", type=Path, help="the design YAML (with simulate: and analysis:)")
    parser.add_argument(
        "--participants", default="20,40,60", help="numbers of participants, comma-separated"
    )
    parser.add_argument("--runs", type=int, default=500, help="simulated datasets per N")
    parser.add_argument("--alpha", type=float, default=0.05)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--format", choices=["text", "json"], default="text")
    parser.add_argument("--plot", type=Path, help="write power against N as a PNG")
    parser.set_defaults(run=_power)


def _power(args: argparse.Namespace) -> int:
    from perceptlab.server.planning.power import plot, simulated_power

    try:
        participants = [int(n) for n in args.participants.split(",") if n.strip()]
    except ValueError:
        raise ValueError(
            f"--participants: '{args.participants}' is not a list of numbers"
        ) from None
    design = load(args.file, check_files=False).design
    table = simulated_power(
        design,
        participants,
        args.runs,
        alpha=args.alpha,
        seed=args.seed,
        progress=lambda message: print(f"... {message}", file=sys.stderr, flush=True),
    )
    text = (
        json.dumps(table.to_dict(), indent=1) + "\n" if args.format == "json" else table.to_text()
    )
    sys.stdout.write(text)
    if args.plot:
        plot(table, args.plot, title=f"{design.slug}: power by simulation")
        print(f"wrote {args.plot}", file=sys.stderr)
    return 0
