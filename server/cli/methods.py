"""`perceptlab methods SLUG`: the Method and Results sections of an experiment
(`perceptlab.server.data.methods`), from its design and its stored responses."""

from __future__ import annotations

import argparse

from perceptlab.server.cli.common import database_session, write

# the formats of perceptlab.server.data.methods_format.FORMATS, said here too so that this
# module imports nothing beyond the standard library when the parser is built
FORMATS = ("md", "tex", "docx-md")

EPILOG = """\
formats (--format):
  md       Markdown to read and edit; what only you know (payment, ethics approval, the
           participants' age) is left in notes marked "Edit:"
  tex      LaTeX sections to paste into a manuscript (UTF-8; \\section, itemize, tabular)
  docx-md  Pandoc's Markdown for Word: pandoc methods.md -o methods.docx
every number in the Results is the report's (perceptlab analyze SLUG), from the same result
"""


def add_methods(parser: argparse.ArgumentParser) -> None:
    parser.formatter_class = argparse.RawDescriptionHelpFormatter
    parser.epilog = EPILOG
    parser.add_argument("slug", help="the experiment")
    parser.add_argument("--format", choices=FORMATS, default="md", help="output format (md)")
    parser.add_argument(
        "--include-pilot", action="store_true", help="describe and analyse the pilot sessions too"
    )
    parser.add_argument("-o", "--output", default=None, help="output file (default: stdout)")
    parser.set_defaults(run=_methods)


def _methods(args: argparse.Namespace) -> int:
    """The text to stdout or `--output`; a design without data yet is an error (exit 1)."""
    from perceptlab.server.data.methods import analysed, gathered, written

    with database_session() as session:
        facts = gathered(session, args.slug, include_pilot=args.include_pilot)
    write(written(facts, analysed(facts), args.format), args.output)
    return 0
