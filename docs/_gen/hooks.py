"""A mkdocs hook: lays out the analysis library's source as the package mkdocstrings reads.

mkdocstrings reads the source without importing it and finds a package by its folder, but
perceptlab's parts live in top-level folders (setuptools `package-dir`). This links them into
build/docs-api/perceptlab/ when mkdocs loads its configuration, before mkdocstrings looks for
its `paths` (a folder missing then is dropped).
"""

from __future__ import annotations

from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
TREE = ROOT / "build" / "docs-api" / "perceptlab"
LINKS = {"__init__.py": ROOT / "perceptlab" / "__init__.py", "analysis": ROOT / "analysis"}


def source_tree() -> None:
    TREE.mkdir(parents=True, exist_ok=True)
    for name, target in LINKS.items():
        link = TREE / name
        if link.is_symlink() and link.resolve() == target.resolve():
            continue
        if link.is_symlink() or link.exists():
            link.unlink()
        link.symlink_to(target)


source_tree()  # at import: mkdocs imports its hooks while it reads the configuration
