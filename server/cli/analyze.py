"""`perceptlab analyze`: the analysis of a CSV file (`--data`) or of an experiment's stored
responses (`SLUG`), as its design declares it, with the flags given on top."""

from __future__ import annotations

import argparse
from pathlib import Path

from perceptlab.analysis import cli as analysis_cli
from perceptlab.server.cli.common import database_session


def add_analyze(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("slug", nargs="?", help="analyse this experiment's stored responses")
    parser.add_argument(
        "--include-pilot", action="store_true", help="with SLUG: analyse the pilot sessions too"
    )
    analysis_cli.add_arguments(parser)
    parser.add_argument(
        "--figures", type=Path, help="with SLUG of a choice design: write its figures (PNG) here"
    )
    parser.add_argument(
        "--n-boot",
        type=int,
        default=None,
        help="with SLUG of a choice design: bootstrap resamples of the thresholds (default 1000)",
    )
    parser.set_defaults(run=_analyze)


def _analyze(args: argparse.Namespace) -> int:
    """`--data FILE.csv` analyses a file; `SLUG` the stored data, as the design's analysis says."""
    if args.slug is None:
        return analysis_cli.run(args)
    from perceptlab.server.review.exclusions import screened_data

    with database_session() as session:
        screened = screened_data(session, args.slug, include_pilot=args.include_pilot)
    if screened.design.trial == "choice":  # the choice report, not an ANOVA
        from perceptlab.server.planning.choice_analysis import run_cli

        return run_cli(screened, args)
    if args.figures or args.n_boot is not None:
        raise ValueError("--figures and --n-boot belong to the report of a choice design")
    from perceptlab.server.planning.analysis_plan import analysis_call, in_design_order

    # the design's analysis section, with the flags that were given on top
    call = analysis_call(screened.design.analysis, analysis_cli.given_options(args))
    if screened.data.empty:
        raise ValueError(f"slug: experiment '{args.slug}' has no responses to analyse yet")
    args.exclusions_report = screened.excluded
    from perceptlab.server.planning.lock import status

    with database_session() as session:
        args.preregistration = status(session, args.slug, call)
    args.title = getattr(args, "title", None) or screened.design.title
    frame = in_design_order(screened.design, screened.data)
    return analysis_cli.run_on_frame(frame, args, call)
