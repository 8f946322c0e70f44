"""The build lock: held by build_clips while it writes, released however its process ends."""

from __future__ import annotations

import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
from perceptlab.stimuli.pipeline.build import ClipSpec, build_clips
from perceptlab.stimuli.pipeline.build_lock import being_built, building

HOLD = """
import sys, time
from pathlib import Path
from perceptlab.stimuli.pipeline.build_lock import building
with building(Path(sys.argv[1])):
    print("held", flush=True)
    time.sleep(60)
"""


@pytest.mark.slow
def test_a_killed_build_leaves_no_lock(tmp_path: Path) -> None:
    holder = subprocess.Popen(
        [sys.executable, "-c", HOLD, str(tmp_path)], stdout=subprocess.PIPE, text=True
    )
    try:
        assert holder.stdout is not None and holder.stdout.readline() == "held\n"
        assert being_built(tmp_path)  # another process's lock
        holder.send_signal(signal.SIGKILL)  # no cleanup of its own
        holder.wait(timeout=10)
        assert not being_built(tmp_path)  # the system released it with the process
    finally:
        holder.kill()


def test_a_build_waits_for_the_build_that_holds_its_folder(tmp_path: Path, capsys) -> None:
    spec = ClipSpec("p", "p.mp4", {}, {})  # a placeholder clip: quick
    built: list[Path] = []
    said = ""
    with building(tmp_path):
        other = threading.Thread(
            target=lambda: built.append(build_clips([spec], tmp_path, progress=False))
        )
        other.start()
        deadline = time.monotonic() + 30
        while "waiting for it" not in said and time.monotonic() < deadline:
            time.sleep(0.05)
            said += capsys.readouterr().err
        assert f"another build is writing to {tmp_path}: waiting for it" in said
        time.sleep(0.5)
        assert not built and not (tmp_path / "p.mp4").exists()  # it waits, writing nothing
    other.join(timeout=30)
    assert built == [tmp_path / "manifest.csv"] and (tmp_path / "p.mp4").is_file()
    assert not being_built(tmp_path)
