"""`perceptlab --help` (and each `perceptlab CMD --help`) starts at once: it imports no HTTP
client, science stack or database toolkit, as `python -X importtime` reports. `build_parser()`
(the docs' CLI reference) knows every command of the table."""

from __future__ import annotations

import argparse
import subprocess
import sys

import pytest
from helpers.paths import ROOT
from perceptlab.server.cli import COMMANDS, build_parser

HEAVY = {"httpx", "pandas", "numpy", "scipy", "statsmodels", "matplotlib"}
# not heavy as such, but `perceptlab --help` has no use for them either
TOP_LEVEL_TOO = {"sqlalchemy", "pydantic", "fastapi", "uvicorn", "yaml", "alembic"}


def imported(*args: str) -> set[str]:
    """The modules a `python -X importtime ARGS` run imports (read from its stderr)."""
    done = subprocess.run(
        [sys.executable, "-X", "importtime", *args],
        cwd=ROOT,
        capture_output=True,
        text=True,
        check=False,
        timeout=120,
    )
    assert done.returncode == 0, done.stderr[-2000:]
    assert "usage: perceptlab" in done.stdout
    names = set()
    for line in done.stderr.splitlines():
        if line.startswith("import time:") and "|" in line:
            module = line.rsplit("|", 1)[1].strip()
            if module != "imported package":  # the header line
                names.add(module)
    assert "argparse" in names  # the report was read
    return names


def packages(modules: set[str]) -> set[str]:
    return {module.split(".")[0] for module in modules}


@pytest.mark.parametrize(
    "args",
    [
        ["-m", "perceptlab", "--help"],
        ["-c", "from perceptlab.server.cli import main; main(['--help'])"],  # the console script
    ],
    ids=["python -m perceptlab", "console script"],
)
def test_help_imports_nothing_heavy(args):
    modules = imported(*args)
    assert not packages(modules) & (HEAVY | TOP_LEVEL_TOO)
    # the table is enough: no command module is imported
    assert not [name for name in modules if name.startswith("perceptlab.server.cli.")]


@pytest.mark.parametrize("command", sorted(COMMANDS))
def test_each_commands_help_imports_nothing_heavy(command):
    assert not packages(imported("-m", "perceptlab", command, "--help")) & HEAVY


def test_the_whole_parser_imports_nothing_heavy():
    code = "from perceptlab.server.cli import build_parser; build_parser().print_help()"
    assert not packages(imported("-c", code)) & HEAVY


def _subcommands(parser: argparse.ArgumentParser) -> dict[str, argparse.ArgumentParser]:
    groups = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    return dict(groups[0].choices) if groups else {}


def test_build_parser_knows_every_command_of_the_table():
    parser = build_parser()
    commands = _subcommands(parser)
    assert list(commands) == list(COMMANDS)
    (group,) = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    helps = {choice.dest: choice.help for choice in group._choices_actions}
    for name, command in COMMANDS.items():
        assert helps[name] == command.help
        sub = commands[name]
        # every command runs something, or is a group whose every command does
        runs = [sub] if "run" in sub._defaults else list(_subcommands(sub).values())
        assert runs and all(callable(p._defaults.get("run")) for p in runs), name
        assert sub.format_help().startswith(f"usage: perceptlab {name}")
