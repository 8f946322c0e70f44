"""A command on the database run where there is none says so and leaves nothing behind: run from
another folder, `perceptlab export` once created an empty perceptlab.db there and failed with a
traceback about a missing table."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

COMMANDS = [["export", "demo"], ["bundle", "demo", "-o", "out"], ["codes", "demo"]]


def perceptlab(*args: str, cwd, database_url: str | None = None):
    env = {k: v for k, v in os.environ.items() if k != "DATABASE_URL"}
    if database_url:
        env["DATABASE_URL"] = database_url
    return subprocess.run(
        [sys.executable, "-m", "perceptlab", *args],
        cwd=cwd,
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
    )


@pytest.mark.parametrize("args", COMMANDS, ids=lambda a: a[0])
def test_no_database_file_is_named_and_not_created(args, tmp_path):
    done = perceptlab(*args, cwd=tmp_path)
    assert done.returncode == 1, done.stderr
    assert "Traceback" not in done.stderr
    assert f"no database at sqlite:///perceptlab.db ({tmp_path}/perceptlab.db does not exist)" in (
        done.stderr
    )
    assert "perceptlab db upgrade" in done.stderr
    assert list(tmp_path.iterdir()) == []  # no empty database, no output


def test_a_database_without_tables_is_named(tmp_path):
    (tmp_path / "other.db").write_bytes(b"")
    done = perceptlab("export", "demo", cwd=tmp_path, database_url="sqlite:///other.db")
    assert done.returncode == 1
    assert "Traceback" not in done.stderr
    assert "the database sqlite:///other.db has no perceptlab tables" in done.stderr


def test_a_server_that_does_not_answer_is_named_without_its_password(tmp_path):
    url = "postgresql://user:hidden@127.0.0.1:9/x"  # port 9 (discard): nothing listens
    done = perceptlab("export", "demo", cwd=tmp_path, database_url=url)
    assert done.returncode == 1
    assert "Traceback" not in done.stderr
    assert "cannot open the database postgresql://user:***@127.0.0.1:9/x" in done.stderr
    assert "hidden" not in done.stderr
