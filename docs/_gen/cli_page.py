"""The reference page of the `perceptlab` command, walked from its argparse parser."""

from __future__ import annotations

import argparse
import importlib
import importlib.util

from pieces import code, first_attribute, md, source_note


def _commands(parser: argparse.ArgumentParser, path: list[str], help_text: str | None):
    yield path, parser, help_text
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            helps = {choice.dest: choice.help for choice in action._choices_actions}
            seen: set[int] = set()
            for name, sub in action.choices.items():
                if id(sub) in seen:  # an alias of a command already listed
                    continue
                seen.add(id(sub))
                yield from _commands(sub, [*path, name], helps.get(name))


def _anchor(path: list[str]) -> str:
    return "-".join(path[1:]) or "perceptlab"


def _argument_rows(parser: argparse.ArgumentParser) -> list[str]:
    formatter = parser._get_formatter()
    exclusive = {
        id(action): group
        for group in parser._mutually_exclusive_groups
        for action in group._group_actions
    }
    rows = []
    for action in parser._actions:
        if isinstance(action, argparse._HelpAction | argparse._SubParsersAction):
            continue
        if action.option_strings:
            metavar = ""
            if action.nargs != 0:
                metavar = " " + formatter._format_args(
                    action, formatter._get_default_metavar_for_optional(action)
                )
            name = ", ".join(f"{option}{metavar}" for option in action.option_strings)
        else:
            name = formatter._format_args(
                action, formatter._get_default_metavar_for_positional(action)
            )
        help_text = formatter._expand_help(action) if action.help else ""
        facts = []
        if action.choices is not None and not isinstance(action.choices, dict):
            facts.append("one of " + ", ".join(code(choice) for choice in action.choices))
        default = action.default
        if (
            action.option_strings
            and default not in (None, False, [], argparse.SUPPRESS)
            and action.nargs != 0
        ):
            facts.append(f"default {code(default)}")
        if action.required and action.option_strings:
            facts.append("required")
        if id(action) in exclusive:
            others = [a.option_strings[0] for a in exclusive[id(action)]._group_actions]
            facts.append(
                ("exactly one of " if exclusive[id(action)].required else "at most one of ")
                + ", ".join(code(o) for o in others)
            )
        if not action.option_strings and action.nargs in ("?", "*"):
            facts.append("optional")
        cell = md(help_text)
        if facts:
            cell = f"{cell} ({'; '.join(facts)})" if cell else "; ".join(facts)
        rows.append(f"| {code(name)} | {cell} |")
    return rows


def cli_page() -> str:
    cli, where = first_attribute(["perceptlab.server.cli"], "main")
    cli = importlib.import_module(where)
    build = getattr(cli, "build_parser", None) or cli._parser
    parser = build()
    commands = list(_commands(parser, ["perceptlab"], None))
    out = ["# The `perceptlab` command\n\n", source_note(f"`{where}.{build.__name__}()`")]
    out.append(md(parser.description) + "\n\n")
    out.append(
        "Every command reads the same [settings](settings.md) from the environment: the "
        "database (`DATABASE_URL`, default `sqlite:///perceptlab.db`), the experiments folder "
        "(`PERCEPTLAB_EXPERIMENTS_DIR`, default `experiments`) and the others. "
        "`perceptlab COMMAND --help` prints the same as each section below.\n\n"
    )
    out.append("| command | what it does |\n|---|---|\n")
    for path, sub, help_text in commands[1:]:
        if any(isinstance(a, argparse._SubParsersAction) for a in sub._actions):
            continue  # a group: its commands are listed
        out.append(f"| [{code(' '.join(path))}](#{_anchor(path)}) | {md(help_text)} |\n")
    out.append("\n")
    for path, sub, help_text in commands[1:]:
        level = "#" * min(len(path), 4)
        out.append(f"{level} `{' '.join(path)}` {{#{_anchor(path)}}}\n\n")
        if help_text:
            out.append(md(help_text[0].upper() + help_text[1:]) + ".\n\n")
        if sub.description and sub.description != help_text:
            out.append(md(sub.description) + "\n\n")
        prefix = "usage: "
        lines = sub.format_usage().removeprefix(prefix).rstrip().split("\n")
        lines[1:] = [line.removeprefix(" " * len(prefix)) for line in lines[1:]]
        usage = "\n".join(lines)
        out.append(f"```text\n{usage}\n```\n\n")
        rows = _argument_rows(sub)
        if rows:
            out.append("| argument | meaning |\n|---|---|\n" + "\n".join(rows) + "\n\n")
        if sub.epilog:
            out.append(md(sub.epilog) + "\n\n")
    return "".join(out)
