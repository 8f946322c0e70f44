"""The `perceptlab` command: one table of commands, each in a module of its group.

:data:`COMMANDS` names every command, the module that holds it and its line of
`perceptlab --help`. Every command module follows one convention: for each of its commands
``NAME`` it defines ``add_NAME(parser)`` (a hyphen in the name is an underscore), which adds
the command's arguments (and its subcommands, if any) and ``parser.set_defaults(run=...)``;
the handler takes the parsed arguments and returns the exit code. Command modules import only
the standard library, :mod:`.common` (the helpers they share) and
:mod:`perceptlab.analysis.options` when they load: what a command needs is imported in its
handler. `perceptlab --help` therefore imports no command module, `perceptlab CMD ...` only
CMD's, and :func:`build_parser` (the whole parser, for the docs) every one, all without the
science stack, the database or the HTTP client.
"""

from __future__ import annotations

import argparse
import sys
from importlib import import_module
from typing import NamedTuple

DESCRIPTION = (
    "The `perceptlab` command. Every subcommand reads the same settings (DATABASE_URL, ...)."
)


class Command(NamedTuple):
    module: str  # perceptlab.server.cli.<module>, which defines add_<name>(parser)
    help: str  # the command's line in `perceptlab --help`


COMMANDS: dict[str, Command] = {
    "serve": Command("serve", "serve every design in a folder"),
    "db": Command("db", "database commands"),
    "export": Command("data", "export an experiment's responses"),
    "validate": Command("designs", "check design files"),
    "schedule": Command("designs", "print the trials a design gives participants"),
    "schema": Command("designs", "print the JSON Schema of the design YAML"),
    "stimuli": Command("stimuli", "build clips; a contact sheet of a design's faces"),
    "codes": Command(
        "data", "the completed sessions' panel ids and codes, for the panel's approval"
    ),
    "clips": Command("data", "clips under their published names"),
    "mturk-question": Command("panels", "print the ExternalQuestion XML for an MTurk-style panel"),
    "prolific": Command(
        "panels",
        "create, publish and review a Prolific study, pay bonuses (PROLIFIC_API_TOKEN)",
    ),
    "delete": Command(
        "data",
        "erase one participant's rows (responses, events, answers, trials, the session)",
    ),
    "participants": Command(
        "data",
        "the participants table: one row per participant (session, between cell, "
        "calibration, device, panel ids), one column per question (as in the Psych-DS export)",
    ),
    "pilot-url": Command(
        "running",
        "print the link of a pilot session (counted in no quota, cell balance, export or analysis)",
    ),
    "recruiting": Command(
        "running",
        "pause, resume or close recruiting (new participants are turned away; started "
        "sessions may finish), or show its state",
    ),
    "simulate": Command("simulate", "simulated participants through the HTTP API"),
    "power": Command("power", "power of the declared analysis, by simulation"),
    "lock": Command("lock", "preregister: freeze design, analysis and exclusions"),
    "bundle": Command(
        "bundle",
        "the replication bundle: Psych-DS data, designs, clip hashes, lock, exclusions, "
        "report and an R script reproducing it",
    ),
    "analyze": Command(
        "analyze", "repeated-measures ANOVA and post hoc, on a CSV or an experiment's data"
    ),
    "methods": Command(
        "methods", "the Method and Results sections, from the design and the data (md, tex)"
    ),
}


def build_parser() -> argparse.ArgumentParser:
    """The whole parser: every command with its arguments (imports every command module)."""
    return _parser(COMMANDS)


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    # The first word that is not an option is the command (the top level has only -h): only
    # its module is imported. Anything else is left to argparse (the help, its errors).
    named = next((word for word in argv if not word.startswith("-")), None)
    parser = _parser([named] if named in COMMANDS else [])
    args = parser.parse_args(argv)
    if not hasattr(args, "run"):
        parser.print_help()
        return 2
    try:
        return args.run(args) or 0
    except (ValueError, RuntimeError) as error:
        from perceptlab.server.design.loading import DesignError

        # A design's problems are already FILE:LINE:COLUMN lines; other errors get the prefix.
        print(error if isinstance(error, DesignError) else f"perceptlab: {error}", file=sys.stderr)
        return 1


def _parser(filled) -> argparse.ArgumentParser:
    """The top level with every command and its help line; the arguments of those `filled`."""
    parser = argparse.ArgumentParser(prog="perceptlab", description=DESCRIPTION)
    commands = parser.add_subparsers(title="commands")
    for name, command in COMMANDS.items():
        sub = commands.add_parser(name, help=command.help)
        if name in filled:
            module = import_module(f"{__name__}.{command.module}")
            getattr(module, "add_" + name.replace("-", "_"))(sub)
    return parser
