"""`perceptlab --help` (and each `perceptlab CMD --help`) starts at once: it imports no HTTP
client, science stack or database toolkit, as `python -X importtime` reports; `validate`,
`schedule`, `export` and `codes` import only what they use (no server app, no science stack, no
database toolkit for a file). `build_parser()` (the docs' CLI reference) knows every command of
the table."""

from __future__ import annotations

import argparse
import os
import subprocess
import sys

import pytest
from helpers.paths import ROOT
from helpers.taking_part import answer_all, app_client, finish, started
from perceptlab.server.cli import COMMANDS, build_parser

HEAVY = {"httpx", "pandas", "numpy", "scipy", "statsmodels", "matplotlib"}
# not heavy as such, but `perceptlab --help` has no use for them either
TOP_LEVEL_TOO = {"sqlalchemy", "pydantic", "fastapi", "uvicorn", "yaml", "alembic"}
# the web server and what only it uses
SERVING = {"fastapi", "starlette", "uvicorn", "httpx"}
NOT_USED = ("perceptlab.server.http", "perceptlab.stimuli")


def imported(*args: str, env: dict[str, str] | None = None, says: str = "usage: perceptlab"):
    """The modules a `python -X importtime ARGS` run imports (read from its stderr); the run
    succeeds and prints `says`."""
    done = subprocess.run(
        [sys.executable, "-X", "importtime", *args],
        cwd=ROOT,
        capture_output=True,
        text=True,
        check=False,
        timeout=120,
        env={**os.environ, **(env or {})},
    )
    assert done.returncode == 0, done.stderr[-2000:]
    assert says in done.stdout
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


def unused(modules: set[str]) -> set[str]:
    """The imported modules of the web server or the stimuli (the analysis's numerical parts
    import numpy: HEAVY finds them; the design's schema reads its `analysis:` options with the
    pure-Python ones)."""
    return {name for name in modules if name.startswith(NOT_USED) or name.split(".")[0] in SERVING}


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
    modules = imported("-m", "perceptlab", command, "--help")
    assert not packages(modules) & (HEAVY | TOP_LEVEL_TOO)
    assert not unused(modules)
    # the package's version (importlib.metadata and a search of the installed distributions)
    # is read only by the web app
    assert "importlib.metadata" not in modules


@pytest.mark.parametrize(
    "args",
    [
        ["validate", "experiments/demo.yaml", "--no-files"],
        ["schedule", "experiments/demo.yaml", "--participants", "2", "--format", "text"],
    ],
    ids=["validate", "schedule"],
)
def test_a_command_on_design_files_imports_no_database_or_server(args):
    modules = imported(
        "-m", "perceptlab", *args, says="demo" if args[0] == "validate" else "participant 2"
    )
    assert not packages(modules) & (HEAVY | {"sqlalchemy", "alembic"})
    assert not unused(modules)


@pytest.fixture
def completed_demo(database_url, experiments_dir) -> str:
    """A database (each kind) with one completed session of the demo."""
    with app_client(database_url, experiments_dir) as client:
        state = started(client, "demo")
        answer_all(client, state)
        assert finish(client, state).status_code == 200
    return database_url


@pytest.mark.parametrize(
    ("args", "row"),
    [
        (["export", "demo"], "\ndemo,"),  # a row of the session's
        (["export", "demo", "--format", "json"], '"demo"'),
        (["codes", "demo"], "\n1\t"),
    ],
    ids=["export", "export json", "codes"],
)
def test_a_command_on_the_database_imports_no_science_stack_or_server(args, row, completed_demo):
    modules = imported("-m", "perceptlab", *args, env={"DATABASE_URL": completed_demo}, says=row)
    assert "sqlalchemy" in packages(modules)  # it did read the database (and the row is there)
    assert not packages(modules) & HEAVY
    assert not unused(modules)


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


@pytest.fixture
def small_csv(tmp_path) -> str:
    """A long-format CSV: 6 participants x 2 x 2 within cells, 2 trials each."""
    lines = ["participant,response,A,B"]
    for p in range(6):
        for i, a in enumerate(("a1", "a2")):
            for j, b in enumerate(("b1", "b2")):
                for trial in range(2):
                    rating = (p * 7 + trial * 3 + 2 * i + j * (p % 3)) % 5 + 1
                    lines.append(f"p{p},{rating},{a},{b}")
    path = tmp_path / "small.csv"
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return str(path)


# the analysis of a CSV needs the command line's table and helpers, pandas, numpy and
# scipy.special (the t, F and chi-square tails) and scipy.linalg: no statistics package, no
# plotting, no database, web server or HTTP client, no other part of the server
ANALYSIS_UNUSED = {"statsmodels", "matplotlib", "sqlalchemy", "pydantic", "yaml", "alembic"}
SERVER_USED = {"perceptlab.server", "perceptlab.server.cli", "perceptlab.server.cli.analyze"}
SERVER_USED |= {"perceptlab.server.cli.common"}


@pytest.mark.parametrize(
    "extra",
    [
        [],
        ["--posthoc", "A:B", "--adjust", "holm"],
        ["--posthoc", "A,B", "--adjust", "tukey"],  # the studentized range: no scipy.stats
        ["--contrast", "A=poly", "--format", "json"],
    ],
    ids=["anova", "post hocs", "tukey", "contrasts json"],
)
def test_analyze_data_imports_no_statistics_package_or_server(extra, small_csv):
    modules = imported(
        "-m", "perceptlab", "analyze", "--data", small_csv, "--within", "A,B", *extra,
        says="A:B",
    )  # fmt: skip
    assert {"pandas", "numpy", "scipy"} <= packages(modules)  # it did analyse
    assert not packages(modules) & (ANALYSIS_UNUSED | SERVING)
    assert not [name for name in modules if name.startswith(("scipy.stats", "scipy.integrate"))]
    server = {name for name in modules if name.startswith("perceptlab.server")}
    assert server <= SERVER_USED, server - SERVER_USED
    assert not [name for name in modules if name.startswith("perceptlab.stimuli")]
