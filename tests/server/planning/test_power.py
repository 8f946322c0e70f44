"""Power by simulation (`perceptlab power`): near alpha for a null effect at N = 2, near 1 for a
big effect at a large N, and equal to the paired t test's exact power where the design is one
(a within factor of two levels on a practically continuous scale)."""

from __future__ import annotations

import math
import subprocess
import sys

import pytest
from helpers.paths import ROOT
from perceptlab.server.design.loading import load_design
from perceptlab.server.planning.power import simulated_power
from scipy.stats import binom, nct
from scipy.stats import t as student_t

# A slider from 0 to 1000 with the mean at 500: clipping never happens at these SDs and the
# rounding to steps of 1 adds only 1/12 to the residual variance.
DESIGN = """\
slug: power-test
title: Power test
scale: {type: slider, min: 0, max: 1000}
factors:
  - {name: head, levels: ["on", "off"]}
  - {name: profile, levels: [model, linear]}
stimuli:
  - {id: a1, file: a1.mp4, levels: {head: "on", profile: model}}
  - {id: a2, file: a2.mp4, levels: {head: "on", profile: linear}}
  - {id: b1, file: b1.mp4, levels: {head: "off", profile: model}}
  - {id: b2, file: b2.mp4, levels: {head: "off", profile: linear}}
blocks: {repetitions: 4}
analysis: {within: [head, profile]}
simulate:
  intercept: 500
  effects: {head: {"on": OFFSET, "off": -OFFSET}}
  participant_sd: 30
  residual_sd: 40
"""
TRIALS_PER_CELL = 4
RESIDUAL_SD = 40


def _design(tmp_path, offset: float):
    path = tmp_path / "power-test.yaml"
    path.write_text(DESIGN.replace("OFFSET", str(offset)))
    return path


def _interval(runs: int, p: float, level: float = 0.999) -> tuple[float, float]:
    """The central `level` binomial interval of a share of `runs` runs with probability p."""
    tail = (1 - level) / 2
    return binom.ppf(tail, runs, p) / runs, binom.isf(tail, runs, p) / runs


@pytest.mark.slow
def test_a_null_effect_at_two_participants_is_significant_at_the_rate_alpha(tmp_path):
    runs = 300
    design = load_design(_design(tmp_path, 0), check_files=False).design
    table = simulated_power(design, [2], runs, seed=4)
    low, high = _interval(runs, 0.05)
    for effect in ("head", "profile", "head:profile"):
        assert low <= table.power[effect][0] <= high, (effect, table.power)
    assert table.failed == {2: 0}


@pytest.mark.slow
def test_a_big_effect_at_a_large_n_has_power_near_one(tmp_path):
    runs = 100
    # head: +-25 (a 50-point difference); one participant's head difference has SD
    # 40 * sqrt(2 / 8) = 20 (8 trials per head level): d = 2.5, exact power at N = 30 > 0.9999.
    design = load_design(_design(tmp_path, 25), check_files=False).design
    table = simulated_power(design, [30], runs, seed=5)
    assert table.power["head"][0] >= _interval(runs, 0.9999)[0]
    assert table.power["head"][0] >= 0.97
    low, high = _interval(runs, 0.05)
    assert low <= table.power["profile"][0] <= high  # the effect declared nowhere else


@pytest.mark.slow
def test_power_equals_the_paired_t_tests_exact_power(tmp_path):
    """head has two levels, so its F(1, N - 1) is the paired t test's t squared: its power is
    P(|T| > t_crit) with T noncentral t(N - 1, delta), delta = sqrt(N) * difference / SD of a
    participant's difference (Cohen 1988, ch. 2; scipy.stats.nct)."""
    runs, n, offset = 300, 8, 8
    sd = math.sqrt(RESIDUAL_SD**2 + 1 / 12) * math.sqrt(2 / (2 * TRIALS_PER_CELL))
    delta = math.sqrt(n) * 2 * offset / sd
    crit = student_t.isf(0.025, n - 1)
    exact = nct.sf(crit, n - 1, delta) + nct.cdf(-crit, n - 1, delta)
    assert 0.3 < exact < 0.8  # a power the test can tell apart from 0, 1 and alpha
    design = load_design(_design(tmp_path, offset), check_files=False).design
    table = simulated_power(design, [n], runs, seed=6)
    low, high = _interval(runs, exact)
    assert low <= table.power["head"][0] <= high, (exact, table.power)


@pytest.mark.slow
@pytest.mark.parametrize("fmt", ["text", "json"])
def test_the_command_prints_each_effect_and_draws_the_plot(tmp_path, fmt):
    plot = tmp_path / "power.png"
    done = subprocess.run(
        [sys.executable, "-m", "perceptlab", "power", str(_design(tmp_path, 25))]
        + ["--participants", "2,4", "--runs", "20", "--plot", str(plot), "--format", fmt],
        cwd=ROOT,
        capture_output=True,
        text=True,
        check=False,
    )
    assert done.returncode == 0, done.stderr
    for effect in ("head", "profile", "head:profile"):
        assert effect in done.stdout
    if fmt == "text":
        assert "N=2" in done.stdout and "±" in done.stdout
    assert plot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.slow
def test_a_design_without_a_model_is_refused_clearly(tmp_path):
    path = tmp_path / "plain.yaml"
    text = DESIGN.split("simulate:")[0]
    path.write_text(text)
    done = subprocess.run(
        [sys.executable, "-m", "perceptlab", "power", str(path), "--runs", "5"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        check=False,
    )
    assert done.returncode == 1 and "declares no simulate: section" in done.stderr


@pytest.mark.parametrize(
    ("effects", "at", "message"),
    [
        ('{hed: {"on": 1}}', '{"on"', "simulate: 'hed' is not a factor of the design"),
        ('{head: {"of": 1}}', "1}", "simulate: 'of' is not a level of head (<head>)"),
        (
            '{"head:profile": {"on": 1}}',
            "1}",
            "simulate: 'on' is not a level of head:profile (<head>:<profile>)",
        ),
    ],
)
def test_a_model_naming_no_factor_or_level_is_refused_where_it_is_written(
    tmp_path, effects, at, message
):
    """The message points at the offending entry's value (line and column, 1-based)."""
    from perceptlab.server.design.loading import DesignError

    text = DESIGN.replace('{head: {"on": OFFSET, "off": -OFFSET}}', effects)
    path = tmp_path / "power-test.yaml"
    path.write_text(text)
    written = f"  effects: {effects}"
    line = text.splitlines().index(written) + 1
    with pytest.raises(DesignError) as raised:
        load_design(path, check_files=False)
    assert f"{path}:{line}:{written.index(at) + 1}: {message}" in str(raised.value)
