"""`perceptlab simulate` on a panel design: the thesis's smile-linearity-head (MTurk-style),
against `perceptlab serve` started with PERCEPTLAB_ALLOW_SIMULATED=true, completes every bot
with the rows the design makes; the same command against a server without the setting is
refused, saying so, and nothing is stored."""

from __future__ import annotations

import csv
import io
import json
import re
import shutil

import pytest
from helpers.clips import build_design_clips
from helpers.paths import ROOT
from helpers.servers import LiveServer

pytestmark = pytest.mark.slow  # clips of 50 smiles, servers in subprocesses

SLUG = "smile-linearity-head"
BOTS = 20


@pytest.fixture(scope="module")
def site(tmp_path_factory):
    """The design and its CSV as shipped, its clips rendered small (64 x 48: the size of a
    clip changes no trial, and 320 x 240 takes minutes) into a folder of its own."""
    folder = tmp_path_factory.mktemp("panel-bots") / "experiments"
    folder.mkdir()
    shutil.copy(ROOT / "experiments" / f"{SLUG}.csv", folder)
    text = (ROOT / "experiments" / f"{SLUG}.yaml").read_text()
    small = text.replace(f"dir: ../stimuli/clips/{SLUG}", "dir: clips")
    small = small.replace("  width: 320\n", "  width: 64\n").replace(
        "  height: 240\n", "  height: 48\n"
    )
    assert small.count("64") > text.count("64") and "dir: clips" in small
    (folder / f"{SLUG}.yaml").write_text(small)
    build_design_clips(folder / f"{SLUG}.yaml")
    return folder


def serve(sqlite_url, site, **env: str) -> LiveServer:
    live = LiveServer(sqlite_url, site, **env)
    live.start()
    return live


def simulate(live: LiveServer, bots: int):
    return live.cli(
        "simulate",
        "--url",
        live.url,
        "--experiment",
        SLUG,
        "--participants",
        str(bots),
        "--concurrency",
        "10",
        "--seed",
        "7",
        "--design",
        str(live.experiments / f"{SLUG}.yaml"),
        "--deadline",
        "300",
    )


def test_twenty_bots_take_the_mturk_style_design_as_designed(sqlite_url, site):
    live = serve(sqlite_url, site, PERCEPTLAB_ALLOW_SIMULATED="true")
    try:
        done = simulate(live, BOTS)
        assert done.returncode == 0, done.stdout + done.stderr
        summary = json.loads(done.stdout)
        assert summary["completed"] == BOTS and summary["errors"] == []
        export = live.cli("export", SLUG)
        assert export.returncode == 0, export.stderr
        listing = live.cli("codes", SLUG, "--format", "json")
        assert listing.returncode == 0, listing.stderr
    finally:
        live.stop()
    rows = list(csv.DictReader(io.StringIO(export.stdout)))
    with (site / f"{SLUG}.csv").open() as table:
        designed = {row["id"] for row in csv.DictReader(table)}
    assert len(designed) == 48
    by_bot: dict[str, list[dict]] = {}
    for row in rows:
        by_bot.setdefault(row["participant"], []).append(row)
    assert len(by_bot) == BOTS
    for answered in by_bot.values():
        main = [row for row in answered if row["practice"] == "false"]
        practice = [row for row in answered if row["practice"] == "true"]
        assert sorted(row["stimulus"] for row in main) == sorted(designed)  # each clip once
        assert [row["stimulus"] for row in practice] == ["practice-1", "practice-2"]
        assert {row["simulated"] for row in answered} == {"true"}
        assert all(0 <= float(row["response"]) <= 100 for row in main)
    codes = json.loads(listing.stdout)["rows"]
    workers = [row["panel_id"] for row in codes]
    assert len(set(workers)) == BOTS  # a made-up MTurk-style worker id each
    assert all(re.fullmatch(r"A[A-Z0-9]{13}", worker) for worker in workers)
    for row in codes:  # each got its code; marked, and (true of a bot) faster than its clips
        assert row["completion_code"]
        assert row["flags"] == "simulated; faster than its clips play", row


def test_without_the_setting_the_bots_are_refused_clearly_and_nothing_is_stored(sqlite_url, site):
    live = serve(sqlite_url, site)
    try:
        done = simulate(live, 2)
        listing = live.cli("participants", SLUG, "--format", "json")
    finally:
        live.stop()
    assert done.returncode == 1
    summary = json.loads(done.stdout)
    assert summary["completed"] == 0 and len(summary["errors"]) == 2
    for error in summary["errors"]:
        assert "HTTP 403" in error and "PERCEPTLAB_ALLOW_SIMULATED=true" in error
    assert listing.returncode == 0, listing.stderr
    assert json.loads(listing.stdout)["rows"] == []
