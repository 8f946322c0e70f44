"""Simulated participants of choice designs (`simulate:` with an observer or worths): the bot
recognises a trial's two clips by their content alone, answers by the declared psychometric
function or Bradley-Terry worths, and 20 such observers running the demo's staircases give
pooled threshold estimates that cover the declared thresholds."""

from __future__ import annotations

import random
from pathlib import Path

import httpx
import pandas as pd
import pytest
from helpers.observers import demo, run_staircases
from perceptlab.analysis import threshold_estimates
from perceptlab.server.catalog.clips import ClipLibrary
from perceptlab.server.design.adaptive import alternative_make, clip_file, grid_clips
from perceptlab.server.design.loading import DesignError, parse_design
from perceptlab.server.planning.simulated_choices import ChoiceClips, ChoiceModel, Sight

DECLARED = {"model": 9.5, "SL": 10.5}  # the demo's simulate: observer thresholds


def fake_grid(design, root: Path, skip: set[str] = frozenset()) -> None:
    """A distinct file at each grid clip's path (recognition needs distinct bytes, not video)."""
    for stimulus in grid_clips(design):
        if stimulus.file not in skip:
            path = root / stimulus.file
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_text(repr(sorted(stimulus.make.items())))


def published(root: Path, file: str) -> str:
    return ClipLibrary(root).name(file)


def test_the_bot_recognises_a_trials_alternatives_and_order_by_content(tmp_path):
    design = demo()
    procedure = design.adaptive.procedures[2]  # SL-from-short
    shorter, longer = (
        clip_file(alternative_make(procedure, alt, 9.5), design.clips)
        for alt in procedure.alternatives
    )
    fake_grid(design, tmp_path, skip={shorter})  # `shorter` is not rendered yet
    clips = ChoiceClips(design, tmp_path)
    fake_grid(design, tmp_path)  # rendered on demand, after the bot first looked
    names = [published(tmp_path, shorter), published(tmp_path, longer)]
    ab, ba = clips.recognise(names), clips.recognise(names[::-1])
    assert (ab.x, ab.yes_position, ba.yes_position) == (9.5, 1, 2)
    assert dict(ab.procedure.levels) == {"profile": "SL"}
    model = design.adaptive.procedures[0]
    model_clip = clip_file(alternative_make(model, model.alternatives[1], 9.5), design.clips)
    assert clips.recognise([names[0], published(tmp_path, model_clip)]) is None  # not a trial
    assert clips.recognise([names[0], "0" * 16 + ".mp4"]) is None


def test_the_observer_answers_by_the_declared_psychometric_function():
    design = demo()
    model = ChoiceModel.of(design)
    procedure = design.adaptive.procedures[0]  # profile model: threshold 9.5, slope 1.2
    # logistic, lapse 0.02: P = 0.98 / (1 + exp(-(x - 9.5) * 1.2)); at x = 9.5, 0.49;
    # at x = 11, 0.98 / (1 + exp(-1.8)) = 0.98 / 1.16530 = 0.8410 (by hand)
    assert model.p_yes(procedure, 9.5, 0.0) == pytest.approx(0.49)
    assert model.p_yes(procedure, 11.0, 0.0) == pytest.approx(0.8410, abs=1e-4)
    assert model.p_yes(procedure, 11.0, 1.5) == pytest.approx(0.49)  # a participant's offset
    sight = Sight(procedure, 11.0, yes_position=2)
    assert model.p_first(sight, 0.0) == pytest.approx(1 - 0.8410, abs=1e-4)
    rng = random.Random(3)
    chosen = [model.choose(sight, 0.0, rng) for _ in range(4000)]
    assert chosen.count(2) / 4000 == pytest.approx(0.8410, abs=0.02)  # 3.4 SE of a proportion
    assert model.choose(None, 0.0, rng) in (1, 2)


PAIRS = """\
slug: pairs-sim
title: Pairs
trial: choice
factors: [{name: profile, levels: [model, SL]}]
stimuli:
  - {id: m, file: m.mp4, levels: {profile: model}}
  - {id: s, file: s.mp4, levels: {profile: SL}}
pairs: {compare: profile}
simulate: SIMULATE
"""


def test_worths_give_bradley_terry_choices():
    design = parse_design(
        PAIRS.replace("SIMULATE", "{worths: {profile: {model: 3, SL: 1}}, lapse: 0.1}"),
        Path("pairs.yaml"),
        check_files=False,
    ).design
    model = ChoiceModel.of(design)
    # w / (w + w') = 3 / 4, a tenth of the trials at random: 0.05 + 0.9 * 0.75 = 0.725
    assert model.p_first(Sight(levels=("model", "SL")), 0.0) == pytest.approx(0.725)
    assert model.p_first(Sight(levels=("SL", "model")), 0.0) == pytest.approx(0.275)


@pytest.mark.parametrize(
    ("simulate", "message"),
    [
        ("{worths: {profile: {model: 3, XX: 1}}}", "'XX' is not a level of profile"),
        ("{worths: {character: {a: 3}}}", "'character' is not the pairs' compare factor"),
        ("{observer: {threshold: 9}}", "observer: the design has no adaptive"),
        ("{intercept: 4}", "choice trials are simulated by observer: or worths:"),
        ("{observer: {threshold: 9, slop: 1}}", "simulate.observer.slop: unknown key"),
    ],
)
def test_a_simulate_model_that_does_not_fit_the_design_is_refused(simulate, message):
    with pytest.raises(DesignError, match=message):
        parse_design(PAIRS.replace("SIMULATE", simulate), Path("pairs.yaml"), check_files=False)


def test_an_observer_on_a_rating_design_is_refused():
    text = (
        "slug: r\ntitle: R\nscale: {type: likert}\nstimuli: [{id: a, file: a.mp4}]\n"
        "simulate: {observer: {threshold: 9}}\n"
    )
    with pytest.raises(DesignError, match="rating trials are simulated by intercept"):
        parse_design(text, Path("r.yaml"), check_files=False)


def test_twenty_observers_give_pooled_thresholds_covering_the_declared_ones():
    design = demo()
    model = ChoiceModel.of(design)
    # A 95 % interval misses now and then: with seed 2 it covers both; with seed 16 the SL
    # interval (10.58, 11.17) misses 10.5, its 20 offsets averaging +0.26 (1.4 SE of 0.18).
    rng = random.Random(2)
    rows, offsets = [], []
    for number in range(1, 21):
        offset, trials = run_staircases(design, model, rng)
        offsets.append(offset)
        rows += [{"participant": number, "trial_index": at, **row} for at, row in enumerate(trials)]
    estimates = threshold_estimates(
        pd.DataFrame(rows), group="profile", n_boot=200, trial_order="trial_index"
    )
    pooled = estimates[estimates["participant"] == "pooled"].set_index("profile")
    sample = sum(offsets) / len(offsets)  # these 20 people's own mean deviation
    for profile, declared in DECLARED.items():
        low, high = pooled.loc[profile, ["threshold_ci_low", "threshold_ci_high"]]
        assert low <= declared <= high, (profile, low, high)
        assert low <= declared + sample <= high, (profile, low, high, sample)
        assert high - low < 1.5  # an interval that says something (SD 0.8 over 20 people)
    assert pooled.loc["model", "threshold"] < pooled.loc["SL", "threshold"]


@pytest.mark.slow
def test_twenty_bots_through_the_server_give_the_declared_thresholds(tmp_path, sqlite_url):
    """The demo (its clips small, rendered on demand) taken by 20 bots through the HTTP API;
    `perceptlab analyze` of the stored answers gives pooled thresholds near the declared ones.

    The server draws each session's seed (trial order, interleaving) at random, so this run
    is not reproducible, and a 95 % interval would miss in one run of twenty: the threshold
    must be within 3.29 SE (a 99.9 % interval; SE = the 95 % interval's half-width / 1.96)."""
    import asyncio
    import json

    from helpers.observers import small_demo
    from helpers.servers import bots_server
    from perceptlab.server.planning.bots import simulate

    design_file = small_demo(tmp_path / "experiments")
    with bots_server(sqlite_url, design_file.parent) as server:
        summary = asyncio.run(
            simulate(server.url, "blink-duration-2afc", 20, 20, seed=7, design_file=design_file)
        )
        assert summary["errors"] == [] and summary["completed"] == 20
        done = server.cli("analyze", "blink-duration-2afc", "--format", "json", "--n-boot", "200")
    assert done.returncode == 0, done.stderr
    result = json.loads(done.stdout)
    assert result["excluded"] == []
    pooled = {row["profile"]: row for row in result["thresholds"] if row["participant"] == "pooled"}
    for profile, declared in DECLARED.items():
        row = pooled[profile]
        se = (row["threshold_ci_high"] - row["threshold_ci_low"]) / 2 / 1.96
        assert abs(row["threshold"] - declared) <= 3.29 * se, row
    assert len({row["participant"] for row in result["thresholds"]}) == 21  # 20 and pooled


PAIRS_LIVE = """\
slug: pairs-bots
title: Pairs of bots
trial: choice
factors: [{name: profile, levels: [model, SL, AL]}]
stimuli:
  - {id: m1, file: m1.mp4, levels: {profile: model}}
  - {id: m2, file: m2.mp4, levels: {profile: model}}
  - {id: s1, file: s1.mp4, levels: {profile: SL}}
  - {id: s2, file: s2.mp4, levels: {profile: SL}}
  - {id: a1, file: a1.mp4, levels: {profile: AL}}
  - {id: a2, file: a2.mp4, levels: {profile: AL}}
pairs: {compare: profile, counterbalance: true}
clips: {dir: clips, width: 64, height: 48}
simulate: {worths: {profile: {model: 4, SL: 2, AL: 1}}}
"""


@pytest.mark.slow
def test_bots_choosing_by_worths_give_their_bradley_terry_scale(tmp_path, sqlite_url):
    """20 bots on fixed pairs (3 levels x 2 stimuli, both orders: 12 trials each) choose by
    the declared worths; the report's Bradley-Terry scale values of the compared factor's
    levels (AL the reference, 0) are near log(2 / 1) = 0.693 for SL and log(4 / 1) = 1.386
    for model: within 3.29 Wald SE (a 99.9 % interval; the server's random session seeds
    make the run irreproducible, and of ten runs' 95 % intervals 2 of 20 missed). 100 bots
    gave 1.41 [1.22, 1.60] and 0.75 [0.57, 0.92]."""
    import asyncio
    import json
    import math

    from helpers.clips import build_design_clips
    from helpers.servers import bots_server
    from perceptlab.server.planning.bots import simulate

    folder = tmp_path / "experiments"
    folder.mkdir()
    design_file = folder / "pairs-bots.yaml"
    design_file.write_text(PAIRS_LIVE)
    build_design_clips(design_file)
    token = "pairs-bots-admin-token-0123456789"
    with bots_server(sqlite_url, folder, PERCEPTLAB_ADMIN_TOKEN=token) as server:
        summary = asyncio.run(
            simulate(server.url, "pairs-bots", 20, 10, seed=6, design_file=design_file)
        )
        assert summary["errors"] == [] and summary["completed"] == 20
        done = server.cli("analyze", "pairs-bots", "--format", "json")
        page = httpx.get(
            f"{server.url}/admin/e/pairs-bots/report",
            headers={"Authorization": f"Bearer {token}"},
            timeout=60,
        )
    assert page.status_code == 200, page.text[:300]  # the dashboard's report: the same tables
    assert "Bradley-Terry scale values: levels of the compared factor" in page.text
    assert 'href="/admin/report.css"' in page.text and "data:image/png" in page.text
    assert done.returncode == 0, done.stderr
    result = json.loads(done.stdout)
    (levels,) = [s for s in result["scales"] if s["what"] == "levels of the compared factor"]
    scale = {row["item"]: row for row in levels["table"]}
    assert scale["AL"]["scale"] == 0
    for item, declared in (("SL", math.log(2)), ("model", math.log(4))):
        assert abs(scale[item]["scale"] - declared) <= 3.29 * scale[item]["se"], scale[item]
    assert sum(row["n"] for row in result["pairs"]) == 240
