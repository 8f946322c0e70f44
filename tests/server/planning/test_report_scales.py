"""The report's figures take their axis from the design's scale: the scale the analysis' dv is
rated on (the only one, the first for `response`, or the one named), nothing for other dvs;
and `perceptlab analyze SLUG --format html` draws them so, with each participant's means."""

from __future__ import annotations

import os
import re
import subprocess
import sys

import pytest
from helpers.paths import DESIGNS, ROOT
from helpers.taking_part import app_client, take_part
from perceptlab.server.design.loading import load_design
from perceptlab.server.planning.reports import scale_range


def design(name: str):
    return load_design(DESIGNS / f"{name}.yaml", check_files=False).design


def test_the_range_is_the_scale_the_dv_is_rated_on():
    assert scale_range(design("assign-test"), "response") == (1, 7)
    assert scale_range(design("slider-test"), "response") == (0, 100)
    two = design("two-scales")  # natural: 7-point; genuine: slider 0-100
    assert scale_range(two, "genuine") == (0, 100)
    assert scale_range(two, "natural") == (1, 7)
    assert scale_range(two, "response") == (1, 7)  # `response` is the first scale's
    assert scale_range(two, "rt_ms") is None  # not a rating: the data's range
    assert scale_range(design("choice-test"), "response") is None


@pytest.mark.slow  # `perceptlab analyze` in a process of its own
def test_analyze_html_draws_on_the_scales_range(sqlite_url, experiments_dir):
    with app_client(sqlite_url, experiments_dir) as client:
        for person in range(4):
            take_part(client, "demo", offset=person)
    env = {
        **os.environ,
        "DATABASE_URL": sqlite_url,
        "PERCEPTLAB_EXPERIMENTS_DIR": str(experiments_dir),
    }
    done = subprocess.run(
        [sys.executable, "-m", "perceptlab", "analyze", "demo", "--format", "html"],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
        check=False,
    )
    assert done.returncode == 0, done.stderr
    ranges = re.findall(r'<svg [^>]*data-range="([^"]+)"', done.stdout)
    assert len(ranges) == 3 and set(ranges) == {"1 7"}  # profile, duration, their interaction
    assert '<g class="participants"' in done.stdout  # each participant's means behind
    assert "<title>How natural is this blink?</title>" in done.stdout
