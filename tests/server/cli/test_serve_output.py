"""What `perceptlab serve` prints as it starts: the URLs first, then each design it cannot serve
as one line with its fix (a fresh checkout has no clips for most designs)."""

from __future__ import annotations

import os
import re
import subprocess
import sys
import time

import pytest
from helpers.clips import build_design_clips
from helpers.servers import free_port

DESIGN = """\
slug: {slug}
title: Serve output
scale: {{type: likert, points: 7}}
factors:
  - {{name: profile, levels: [model, linear]}}
stimuli:
  - {{id: {slug}-m, file: m.mp4, levels: {{profile: model}}}}
  - {{id: {slug}-l, file: l.mp4, levels: {{profile: linear}}}}
clips: {{dir: clips/{slug}, width: 64, height: 48}}
"""


@pytest.mark.slow
def test_the_urls_come_first_and_each_design_not_served_is_one_line_with_its_fix(tmp_path):
    folder = tmp_path / "experiments"
    folder.mkdir()
    for slug in ("served", "unbuilt"):
        (folder / f"{slug}.yaml").write_text(DESIGN.format(slug=slug))
    (folder / "broken.yaml").write_text("slug: broken\ntitle: [unclosed\n")
    build_design_clips(folder / "served.yaml")
    env = {**os.environ, "DATABASE_URL": f"sqlite:///{tmp_path / 'db.sqlite'}"}
    env.pop("PERCEPTLAB_ADMIN_TOKEN", None)
    cli = [sys.executable, "-m", "perceptlab"]
    subprocess.run([*cli, "db", "upgrade"], env=env, check=True, capture_output=True)
    serve = [*cli, "serve", "--port", str(free_port()), "--experiments", str(folder)]
    process = subprocess.Popen(
        serve, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    lines: list[str] = []
    try:
        deadline = time.monotonic() + 60
        wanted = ("broken.yaml", "unbuilt.yaml")
        while time.monotonic() < deadline and not all(
            any(name in line for line in lines) for name in wanted
        ):
            line = process.stdout.readline()  # type: ignore[union-attr]
            if not line:
                break
            lines.append(line.rstrip("\n"))
    finally:
        process.terminate()
        _, errors = process.communicate(timeout=20)
    urls = [n for n, line in enumerate(lines) if line.startswith("Participant URL:")]
    assert len(urls) == 1 and lines[urls[0]].endswith("/e/served"), lines
    heading = next(n for n, line in enumerate(lines) if line.startswith("Not served (2;"))
    assert urls[0] < heading, lines
    listed = lines[heading + 1 :]
    unbuilt = next(line for line in listed if "unbuilt.yaml" in line)
    assert "2 clips not built" in unbuilt
    assert unbuilt.endswith(f"build with: perceptlab stimuli build {folder / 'unbuilt.yaml'}")
    assert any(re.search(r"broken\.yaml:\d+:\d+: YAML syntax", line) for line in listed), listed
    assert "design not served" not in errors  # listed once, on stdout, not logged as well
