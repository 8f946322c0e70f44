"""Every test module's file name is unique across the suite: the folders have no __init__.py
(pytest imports each module by its base name, with tests/ on the path), so two test_x.py in two
folders cannot both be collected."""

from __future__ import annotations

from collections import Counter

from helpers.paths import ROOT


def test_no_two_test_modules_share_a_file_name():
    names = Counter(path.name for path in (ROOT / "tests").rglob("test_*.py"))
    assert [name for name, count in names.items() if count > 1] == []
