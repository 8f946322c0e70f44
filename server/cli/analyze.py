"""`perceptlab analyze`: the analysis of a CSV file (`--data`) or of an experiment's stored
responses (`SLUG`), as its design declares it, with the flags given on top.

The option lists are the library's (:mod:`perceptlab.analysis.options`, standard library
only); the analysis itself (pandas, scipy, matplotlib) is imported when the command runs.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from perceptlab.analysis.options import (
    ADJUSTMENTS,
    CONTRAST_ADJUSTMENTS,
    DDF_METHODS,
    ERRORS,
    FORMATS,
    MODELS,
)
from perceptlab.server.cli.common import database_session, write

if TYPE_CHECKING:
    from collections.abc import Callable

EPILOG = f"""\
models (--model, --error):
  multivariate  (default; afex's) post hocs with each contrast's own error from the
                within-group covariance of the cells, df = N - groups
  univariate    post hocs with emmeans' univariate model: the aov error strata combined,
                Satterthwaite df (sphericity assumed within each stratum)
  mixed         a trial-level linear mixed model (lme4's REML fit) with --random terms:
                type 3 F tests and post hocs with Satterthwaite df (lmerTest, emmeans)
  --ddf kenward-roger  the mixed model's tests, SEs and post hocs with Kenward-Roger df
                and adjusted covariance (pbkrtest's KRmodcomp, vcovAdj); default satterthwaite
  --error pooled  every within effect against one participant x cell residual, as
                aov(y ~ A*B + Error(participant)); its post hocs use that error too
every --adjust ({", ".join(ADJUSTMENTS)}) uses the chosen model's standard
errors and df; the adjustment changes only p-values and intervals. Tukey: studentized
range with each contrast's df (Tukey-Kramer for unequal n); Holm's intervals are
Bonferroni's. The ANOVA table always shows the uncorrected F with Greenhouse-Geisser and
Huynh-Feldt epsilons; headlines name the correction they use.

planned contrasts (--contrast, repeatable; the post hocs' error model, --contrast-adjust):
  duration=poly           linear, quadratic, cubic trends (emmeans' poly: integer weights
                          of equally spaced levels in their order, whatever their values)
  duration=poly2          trends up to quadratic
  duration|character=poly the trends within each character (a family per character)
  "profile=model vs SL:1,0,-1,0,0; AL vs SL:0,1,-1,0,0"
                          custom weights, one per level in the design's order (A:B: per
                          cell, the first factor fastest); fractions such as 1/3 allowed
  --contrast-adjust none (default, as emmeans), bonferroni, holm or sidak within each family
"""


def add_analyze(parser: argparse.ArgumentParser) -> None:
    """The command's arguments. Every analysis option defaults to None ("not given"), so a
    design's declared analysis applies unless a flag says otherwise."""
    parser.formatter_class = argparse.RawDescriptionHelpFormatter
    parser.epilog = EPILOG
    parser.add_argument("slug", nargs="?", help="analyse this experiment's stored responses")
    parser.add_argument(
        "--include-pilot", action="store_true", help="with SLUG: analyse the pilot sessions too"
    )
    parser.add_argument("--data", help="long-format CSV file, one row per trial")
    parser.add_argument("--dv", default=None, help="response column (default: response)")
    parser.add_argument("--subject", default=None, help="participant column (default: participant)")
    parser.add_argument("--within", default=None, help="within factors, comma-separated: A,B")
    parser.add_argument("--between", default=None, help="between factors, comma-separated")
    parser.add_argument(
        "--posthoc",
        action="append",
        default=None,
        help="effect to compare pairwise, e.g. A or A:B (repeatable, or A,B)",
    )
    parser.add_argument(
        "--adjust",
        choices=ADJUSTMENTS,
        default=None,
        help="multiple-comparison correction (default: bonferroni)",
    )
    parser.add_argument(
        "--model", choices=MODELS, default=None, help="error model (default: multivariate)"
    )
    parser.add_argument(
        "--error", choices=ERRORS, default=None, help="ANOVA error terms (default: separate)"
    )
    parser.add_argument(
        "--random",
        default=None,
        help="mixed-model random terms, comma-separated: participant,stimulus "
        "('head | participant' adds a slope)",
    )
    parser.add_argument(
        "--ddf", choices=DDF_METHODS, default=None, help="mixed-model df (default: satterthwaite)"
    )
    parser.add_argument(
        "--simple",
        default=None,
        help="for interaction post hocs: compare this factor within each "
        "level of the others ('all' for every factor)",
    )
    parser.add_argument(
        "--contrast",
        action="append",
        default=None,
        help="planned contrast, e.g. duration=poly or 'profile=model vs SL:1,0,-1,0,0' "
        "(repeatable; see below)",
    )
    parser.add_argument(
        "--contrast-adjust",
        choices=CONTRAST_ADJUSTMENTS,
        default=None,
        help="correction within each family of planned contrasts (default: none)",
    )
    parser.add_argument(
        "--observed", default=None, help="measured (not manipulated) between factors, for η²G"
    )
    parser.add_argument("--format", choices=FORMATS, default="text", help="output format")
    parser.add_argument(
        "--scale-range",
        nargs=2,
        type=float,
        metavar=("LOW", "HIGH"),
        default=None,
        help="with --format html: the figures' y axis, the rating scale's ends, e.g. 1 7 "
        "(default: with SLUG the design's scale, with --data the data's range)",
    )
    parser.add_argument("-o", "--output", default=None, help="output file (default: stdout)")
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
        return run_csv(args)
    from perceptlab.server.review.exclusions import screened_data

    with database_session() as session:
        screened = screened_data(session, args.slug, include_pilot=args.include_pilot)
    if screened.design.trial == "choice":  # the choice report, not an ANOVA
        from perceptlab.server.planning.choice_analysis import run_cli

        return run_cli(screened, args)
    if args.figures or args.n_boot is not None:
        raise ValueError("--figures and --n-boot belong to the report of a choice design")
    if screened.data.empty:
        raise ValueError(f"slug: experiment '{args.slug}' has no responses to analyse yet")
    from perceptlab.server.planning import reports

    # the design's analysis section, with the flags that were given on top
    with database_session() as session:
        declared = reports.declared(
            session, args.slug, given=given_options(args), screened=screened
        )
    args.title = getattr(args, "title", None) or declared.design.title
    if getattr(args, "format", "text") == "html":  # the figures need the data and the scale

        def page() -> str:
            return reports.html(declared, None, _progress, args.title, _scale_range(args))

        return _written(page, args)
    return _written(lambda: _formatted(reports.analysed(declared, _progress), args), args)


def _names(text: str | None) -> list[str] | None:
    if text is None:
        return None
    return [t.strip() for t in text.split(",") if t.strip()]


def given_options(args) -> dict:
    """The analysis options the user gave (None for every flag left out)."""
    posthoc = getattr(args, "posthoc", None)
    return {
        "dv": getattr(args, "dv", None),
        "subject": getattr(args, "subject", None),
        "within": _names(getattr(args, "within", None)),
        "between": _names(getattr(args, "between", None)),
        "observed": _names(getattr(args, "observed", None)),
        "posthoc": None if posthoc is None else [e for item in posthoc for e in _names(item)],
        "simple": getattr(args, "simple", None),
        "adjust": getattr(args, "adjust", None),
        "model": getattr(args, "model", None),
        "error": getattr(args, "error", None),
        "random": _names(getattr(args, "random", None)),
        "contrasts": getattr(args, "contrast", None),
        "contrast_adjust": getattr(args, "contrast_adjust", None),
        "ddf": getattr(args, "ddf", None),
    }


def library_call(given: dict) -> dict:
    """``analyze`` keyword arguments from the given options and the library's defaults."""
    call = {
        "dv": "response",
        "subject": "participant",
        "within": [],
        "between": [],
        "observed": [],
        "posthoc": [],
        "simple": False,
        "adjust": "bonferroni",
        "model": None,
        "error": "separate",
        "random": None,
        "contrasts": [],
        "contrast_adjust": "none",
        "ddf": "satterthwaite",
    }
    call.update({k: v for k, v in given.items() if v is not None})
    if call["simple"] == "all":
        call["simple"] = True
    return call


def _error(message: str) -> int:
    print(f"perceptlab analyze: error: {message}", file=sys.stderr)
    return 2


def _progress(message: str) -> None:
    print(f"... {message}", file=sys.stderr, flush=True)


def render(frame, args, call: dict | None = None) -> str:
    """Run the analysis ``call`` (default: from ``args``' flags) on ``frame``; format it.

    Raises ValueError for a bad column or factor name (the message names it).
    """
    from perceptlab.analysis.report.result import analyze

    call = call if call is not None else library_call(given_options(args))
    result = analyze(
        frame,
        **call,
        exclusions_report=getattr(args, "exclusions_report", None),
        progress=_progress if getattr(args, "progress", True) else None,
    )
    if getattr(args, "preregistration", None):  # {"message", "matches", ...} from the caller
        result["meta"]["preregistration"] = args.preregistration
    return _formatted(result, args, frame)


def _formatted(result: dict, args, frame=None) -> str:
    """A result of `analyze()` in ``args``' format (json, text or html, titled ``args.title``)."""
    from perceptlab.analysis.report.text import to_text

    fmt = getattr(args, "format", "text")
    if fmt == "json":
        return json.dumps(result, indent=2, allow_nan=False, ensure_ascii=False) + "\n"
    if fmt == "html":
        from perceptlab.analysis.report.html import to_html  # matplotlib: only for this format

        title = getattr(args, "title", None)
        return to_html(result, frame, title=title, scale_range=_scale_range(args))
    return to_text(result)


def _scale_range(args) -> tuple[float, float] | None:
    """`--scale-range LOW HIGH`, checked (a ValueError names the flag)."""
    given = getattr(args, "scale_range", None)
    if given is None:
        return None
    low, high = given
    if not low < high:
        raise ValueError(f"--scale-range: LOW ({low:g}) must be below HIGH ({high:g})")
    return low, high


def run_on_frame(frame, args, call: dict | None = None) -> int:
    """Analyse an in-memory long-format frame (e.g. stored data); write the output.

    ``call`` is the keyword arguments of ``analyze`` (default: the flags in ``args``);
    ``args`` gives format, output, title and exclusions_report.
    Returns 0, or 2 after printing a one-line error for a bad argument.
    """
    return _written(lambda: render(frame, args, call), args)


def _written(text: Callable[[], str], args) -> int:
    """The text made by ``text()`` to ``args.output`` or stdout: 0; or 2 after printing the
    one-line error of a ValueError it raised (a bad column, factor or option)."""
    try:
        made = text()
    except ValueError as exc:
        return _error(str(exc))
    write(made, getattr(args, "output", None) or None)
    return 0


def run_csv(args) -> int:
    """``perceptlab analyze --data FILE.csv ...``; returns the exit code."""
    import pandas as pd

    if not args.data:
        return _error("--data FILE.csv is required")
    try:
        frame = pd.read_csv(args.data)
    except FileNotFoundError:
        return _error(f"data file {args.data!r} not found")
    except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError) as exc:
        return _error(f"cannot read {args.data!r} as CSV: {exc}")
    return run_on_frame(frame, args)
