"""Bots that rate like people (`simulate:` in the design): against a live server, their ratings
give the declared analysis the declared effect, a null model gives none, the exclusion rules
keep them (playback reported, catch trials answered), and their sessions are marked simulated
and left out of the dashboard's timing."""

from __future__ import annotations

import asyncio
import csv
import io
import json
import math
import time
from datetime import datetime

import httpx
import pandas as pd
import pytest
from helpers.clips import build_design_clips
from helpers.servers import LiveServer
from perceptlab.analysis.report.result import analyze
from perceptlab.server.catalog.clips import mp4_seconds
from perceptlab.server.planning.bots import simulate
from scipy.stats import norm

pytestmark = pytest.mark.slow  # bots on `perceptlab serve` in a subprocess

TOKEN = "bots-test-admin-token-0123456789"
MEANS = {"model": 5.0, "linear": 4.0, "ease": 3.0}  # declared: intercept 4, offsets +1, 0, -1
PARTICIPANT_SD, RESIDUAL_SD = 0.3, 0.8
DESIGN = """\
slug: SLUG
title: Bots rating
scale: {type: likert, points: 7}
factors:
  - {name: profile, levels: [model, linear, ease]}
stimuli:
  - {id: m1, file: m1.mp4, levels: {profile: model}}
  - {id: m2, file: m2.mp4, levels: {profile: model}}
  - {id: m3, file: m3.mp4, levels: {profile: model}}
  - {id: l1, file: l1.mp4, levels: {profile: linear}}
  - {id: l2, file: l2.mp4, levels: {profile: linear}}
  - {id: l3, file: l3.mp4, levels: {profile: linear}}
  - {id: e1, file: e1.mp4, levels: {profile: ease}}
  - {id: e2, file: e2.mp4, levels: {profile: ease}}
  - {id: e3, file: e3.mp4, levels: {profile: ease}}
catch_trials:
  - {id: press-one, file: press-one.mp4, answer: 1}
blocks: {repetitions: 2}
practice:
  stimuli: [{id: practice-1, file: practice-1.mp4}]
clips: {dir: clips, width: 64, height: 48}
analysis: {within: [profile], exclusions: {max_failed_catch: 0, require_played: true}}
simulate:
  intercept: 4
  effects: EFFECTS
  participant_sd: 0.3
  residual_sd: 0.8
"""


SHORT = """\
slug: bots-short
title: Two clips
scale: {type: likert, points: 7}
factors:
  - {name: profile, levels: [model, linear]}
stimuli:
  - {id: m1, file: m1.mp4, levels: {profile: model}}
  - {id: l1, file: l1.mp4, levels: {profile: linear}}
clips: {dir: clips, width: 64, height: 48}
simulate: {intercept: 4}
"""


def _expected_rating(mean: float, sd: float, points: int = 7) -> float:
    """E[clip(round(mean + N(0, sd)), 1, points)]: the model's Likert mean, from the normal
    CDF (a point k collects (k - 0.5, k + 0.5), the ends collect the tails)."""
    cuts = [norm.cdf((k + 0.5 - mean) / sd) for k in range(1, points)]
    probabilities = [b - a for a, b in zip([0.0, *cuts], [*cuts, 1.0], strict=True)]
    return sum(k * p for k, p in zip(range(1, points + 1), probabilities, strict=True))


@pytest.fixture(scope="module")
def site(tmp_path_factory):
    """Two designs on one clip folder: one with a profile effect, one with none."""
    folder = tmp_path_factory.mktemp("bots") / "experiments"
    folder.mkdir()
    effect = "{profile: {model: 1.0, ease: -1.0}}"
    (folder / "bots-effect.yaml").write_text(
        DESIGN.replace("SLUG", "bots-effect").replace("EFFECTS", effect)
    )
    (folder / "bots-null.yaml").write_text(
        DESIGN.replace("SLUG", "bots-null").replace("EFFECTS", "{}")
    )
    build_design_clips(folder / "bots-effect.yaml")
    (folder / "bots-short.yaml").write_text(SHORT)  # two of the same clips, for --realtime
    return folder


@pytest.fixture
def server(site, sqlite_url):
    live = LiveServer(sqlite_url, site, PERCEPTLAB_ADMIN_TOKEN=TOKEN)
    live.start()
    yield live
    live.stop()


def _analysis(server: LiveServer, slug: str) -> dict:
    done = server.cli("analyze", slug, "--format", "json")
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout)


def test_bots_with_a_declared_effect_give_the_analysis_that_effect(server, site):
    n = 30
    summary = asyncio.run(
        simulate(server.url, "bots-effect", n, 6, seed=3, design_file=site / "bots-effect.yaml")
    )
    assert summary["errors"] == [] and summary["completed"] == n
    result = _analysis(server, "bots-effect")
    # every bot is kept: playback reported, the catch trial answered as instructed
    assert result["excluded"] == [] and result["meta"]["n_participants"] == n
    (profile,) = [row for row in result["anova"] if row["effect"] == "profile"]
    assert profile["p"] < 1e-6 and profile["df1"] == 2
    # Each cell mean within 4 SE of the model's: SE^2 = participant_sd^2 / n + residual_sd^2 /
    # (n * 6 trials per cell) (a mean of n participants' means of 6 trials each).
    se = math.sqrt(PARTICIPANT_SD**2 / n + RESIDUAL_SD**2 / (n * 6))
    total_sd = math.hypot(PARTICIPANT_SD, RESIDUAL_SD)
    cells = {
        row["profile"]: row["mean"] for row in result["descriptives"] if row["effect"] == "profile"
    }
    for level, mean in MEANS.items():
        assert abs(cells[level] - _expected_rating(mean, total_sd)) < 4 * se, (level, cells)


def test_a_null_model_gives_no_effect_in_most_samples(server, site):
    """40 bots under no effect, analysed as 8 samples of 5: under the null each is significant
    with probability .05, so 3 or more of 8 has probability 0.0058 (binomial(8, .05))."""
    summary = asyncio.run(
        simulate(server.url, "bots-null", 40, 8, seed=11, design_file=site / "bots-null.yaml")
    )
    assert summary["errors"] == [] and summary["completed"] == 40
    export = server.cli("export", "bots-null")
    frame = pd.DataFrame(list(csv.DictReader(io.StringIO(export.stdout))))
    frame = frame[(frame["practice"] == "false") & (frame["catch"] == "false")]
    assert set(frame["response"]) <= {str(k) for k in range(1, 8)}  # integers, not "5.0"
    frame["response"] = frame["response"].astype(int)
    people = sorted(frame["participant"].unique(), key=int)
    significant = 0
    for sample in range(8):
        chosen = frame[frame["participant"].isin(people[sample * 5 : sample * 5 + 5])]
        (row,) = analyze(chosen, within="profile")["anova"]
        significant += row["p"] < 0.05
    assert significant <= 2


def test_simulated_sessions_are_marked_and_out_of_the_dashboard_timing(server, site):
    asyncio.run(
        simulate(server.url, "bots-null", 3, 3, seed=5, design_file=site / "bots-null.yaml")
    )
    export = server.cli("export", "bots-null")
    rows = list(csv.DictReader(io.StringIO(export.stdout)))
    assert rows and {row["simulated"] for row in rows} == {"true"}
    # playback reported as the page does: shown, the clip's whole length, then the rating opened
    seconds = mp4_seconds(site / "clips" / "m1.mp4")
    assert seconds and seconds > 1
    for row in rows:
        shown, enabled, answered = (
            datetime.fromisoformat(row[name])
            for name in ("shown_at", "rating_enabled_at", "responded_at")
        )
        assert (enabled - shown).total_seconds() >= seconds
        assert (answered - enabled).total_seconds() * 1000 == pytest.approx(
            float(row["rt_ms"]), abs=1
        )
    reply = httpx.get(
        f"{server.url}/admin/e/bots-null", headers={"Authorization": f"Bearer {TOKEN}"}
    )
    assert reply.status_code == 200, reply.text
    dashboard = reply.json()
    assert dashboard["completed"] == 3 and dashboard["simulated"] == 3
    assert dashboard["median_minutes"] is None  # only bots completed: no time to show


def test_realtime_bots_take_as_long_as_the_clips_play(server, site):
    started = time.monotonic()
    summary = asyncio.run(
        simulate(
            server.url,
            "bots-short",
            1,
            1,
            seed=2,
            design_file=site / "bots-short.yaml",
            realtime=True,
        )
    )
    elapsed = time.monotonic() - started
    assert summary["completed"] == 1 and summary["errors"] == []
    playing = mp4_seconds(site / "clips" / "m1.mp4") + mp4_seconds(site / "clips" / "l1.mp4")
    rt_s = sum(
        float(row["rt_ms"]) / 1000
        for row in csv.DictReader(io.StringIO(server.cli("export", "bots-short").stdout))
    )
    assert elapsed >= playing + rt_s
