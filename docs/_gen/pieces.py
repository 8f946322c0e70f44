"""What the reference pages share: the repository's root, where the command imports a name
from, and text made safe for Markdown."""

from __future__ import annotations

import importlib
import importlib.util
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def first_attribute(modules: list[str], name: str):
    """`name` from the first of `modules` that has it (the code is being moved between
    folders: the newest place is tried first)."""
    for module in modules:
        try:
            found = importlib.import_module(module)
        except ModuleNotFoundError:
            continue
        if hasattr(found, name):
            return getattr(found, name), module
    raise RuntimeError(f"docs: none of {modules} has {name!r}; update docs/_gen/reference.py")


def cli_imports(name: str) -> list[str]:
    """The modules the `perceptlab` command imports `name` from, read from its source (a module
    server/cli.py, or a package server/cli/ with one module per command group)."""
    import ast

    spec = importlib.util.find_spec("perceptlab.server.cli")
    if spec is None or spec.origin is None:
        return []
    origin = Path(spec.origin)
    files = sorted(origin.parent.rglob("*.py")) if origin.name == "__init__.py" else [origin]
    found = []
    for file in files:
        package = "perceptlab.server.cli" if origin.name == "__init__.py" else "perceptlab.server"
        if origin.name == "__init__.py":
            package = ".".join([package, *file.relative_to(origin.parent).parent.parts])
        for node in ast.walk(ast.parse(file.read_text(encoding="utf-8"))):
            if isinstance(node, ast.ImportFrom) and any(a.name == name for a in node.names):
                if node.level:
                    base = package.split(".")[: len(package.split(".")) - node.level + 1]
                    module = ".".join([*base, node.module] if node.module else base)
                else:
                    module = node.module
                if module not in found:
                    found.append(module)
    return found


def md(text: str | None) -> str:
    """Plain text (argparse help, schema descriptions, docstrings) made safe for a Markdown
    table cell: Sphinx roles (:func:`x`) become code, and outside code nothing is markup."""
    if not text:
        return ""
    text = " ".join(str(text).split())
    text = re.sub(r":[a-z]+:`~?([^`]+)`", r"`\1`", text)
    parts = re.split(r"(`[^`]*`)", text)
    return "".join(
        part if part.startswith("`") else re.sub(r"([\\*_|<>\[\]])", r"\\\1", part)
        for part in parts
    )


def code(text) -> str:
    text = str(text)
    return f"`` {text} ``" if "`" in text else f"`{text}`"


def source_note(*where: str) -> str:
    return (
        '!!! note "Generated"\n'
        f"    This page is written from the code when the site is built ({', '.join(where)}).\n"
        "    Edit the code, not the page.\n\n"
    )
