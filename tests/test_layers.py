"""What each part of perceptlab may import (docs/explanation/architecture.md says the same).

Read from the source with `ast`, so a forbidden import fails here before it ships.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest
from helpers.paths import ROOT

FOLDERS = {
    "perceptlab": ROOT / "perceptlab",
    "perceptlab.server": ROOT / "server",
    "perceptlab.analysis": ROOT / "analysis",
    "perceptlab.stimuli": ROOT / "stimuli",
    "perceptlab.migrations": ROOT / "migrations",
}
# A part may import the parts listed for it (and itself); anything not perceptlab is free.
BASE = {"perceptlab.server.refusal", "perceptlab.server.config"}
# The study's features (server/<feature>/) may use each other, the design, the store and the
# libraries; never the HTTP layer or the command line, which sit on top of them.
FEATURES = [
    "perceptlab.server.catalog",
    "perceptlab.server.participation",
    "perceptlab.server.trust",
    "perceptlab.server.data",
    "perceptlab.server.review",
    "perceptlab.server.planning",
    "perceptlab.server.panels",
]
FEATURE_MAY_USE = {
    *BASE,
    *FEATURES,
    "perceptlab.server.schemas",
    "perceptlab.server.messages",
    "perceptlab.server.design",
    "perceptlab.server.store",
    "perceptlab.analysis",
    "perceptlab.stimuli",
}
# The analysis's modules that import no numpy, pandas or scipy (tests/analysis/test_public_api.py)
PURE_ANALYSIS = {
    "perceptlab.analysis.options",
    "perceptlab.analysis.anova.contrast_spec",
    "perceptlab.analysis.mixed.random_spec",
}
ALLOWED = {
    "perceptlab.analysis": set(),
    "perceptlab.stimuli": set(),
    "perceptlab.server.refusal": set(),
    "perceptlab.server.config": set(),
    "perceptlab.server.messages": set(),  # the participant's texts: a design names its language
    "perceptlab.server.schemas": {"perceptlab.server.refusal"},  # the API's shapes
    # the design reads its `analysis:` options with the analysis's own pure-Python modules
    "perceptlab.server.design": {
        "perceptlab.server.refusal",
        "perceptlab.server.messages",
        *PURE_ANALYSIS,
    },
    "perceptlab.server.store": BASE,
    **{feature: FEATURE_MAY_USE for feature in FEATURES},
    "perceptlab.migrations": {"perceptlab.server.config", "perceptlab.server.store"},
}
GENERIC = {"server", "analysis", "stimuli", "migrations", "web"}


def _modules() -> list[tuple[str, Path]]:
    found = []
    for package, folder in FOLDERS.items():
        for path in sorted(folder.rglob("*.py")):
            parts = path.relative_to(folder).with_suffix("").parts
            name = ".".join([package, *parts]).removesuffix(".__init__")
            found.append((name, path))
    return found


def _imports(name: str, path: Path) -> set[str]:
    tree = ast.parse(path.read_text(), str(path))
    package = name if path.name == "__init__.py" else name.rsplit(".", 1)[0]
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:  # relative: resolve against the module's package
                base = package.split(".")
                base = base[: len(base) - node.level + 1]
                names.add(".".join([*base, node.module] if node.module else base))
            else:
                names.add(node.module)
    return names


def _part(module: str) -> str | None:
    """The most specific entry of ALLOWED that `module` belongs to."""
    matches = [part for part in ALLOWED if module == part or module.startswith(part + ".")]
    return max(matches, key=len) if matches else None


MODULES = _modules()


@pytest.mark.parametrize(("name", "path"), MODULES, ids=[name for name, _ in MODULES])
def test_imports_respect_the_layers(name: str, path: Path) -> None:
    imported = _imports(name, path)
    generic = {module for module in imported if module.split(".")[0] in GENERIC}
    assert not generic, f"{path}: imports generic top-level names {sorted(generic)}"
    part = _part(name)
    if part is None:  # the http layer and the command line may use every part
        return
    allowed = ALLOWED[part] | {part}
    bad = {
        module
        for module in imported
        if module.startswith("perceptlab.")
        and not any(module == a or module.startswith(a + ".") for a in allowed)
    }
    assert not bad, f"{path} ({part}) may not import {sorted(bad)}"


def test_every_part_is_checked() -> None:
    assert len(MODULES) > 50
    assert {_part(name) for name, _ in MODULES} >= set(ALLOWED) - {"perceptlab.migrations"}


def test_the_tests_share_helpers_and_never_import_each_other() -> None:
    """What test modules share lives in tests/helpers (imported as `helpers`); a test module
    importing another, or conftest.py, would load it twice or depend on collection order."""
    wrong = {}
    for path in sorted((ROOT / "tests").rglob("*.py")):
        tree = ast.parse(path.read_text(), str(path))
        for node in ast.walk(tree):
            if isinstance(node, ast.Import):
                modules = [alias.name for alias in node.names]
            elif isinstance(node, ast.ImportFrom) and not node.level:
                modules = [node.module]
            else:
                continue
            for module in modules:
                first = module.split(".")[0]
                if first in {"tests", "conftest"} or first.startswith("test_"):
                    wrong.setdefault(str(path.relative_to(ROOT)), []).append(module)
    assert wrong == {}
