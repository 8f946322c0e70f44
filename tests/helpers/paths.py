"""Where things are: the repository, its experiments and the tests' own data folders."""

from __future__ import annotations

from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
EXPERIMENTS = ROOT / "experiments"
TESTS = ROOT / "tests"
DESIGNS = TESTS / "designs"
