"""`perceptlab methods` of the thesis's adaptive 2AFC design, blink-duration-2afc: 20 bots
(its `simulate:` observers) run its staircases through the server, and the Results' order
bias and pooled thresholds are the choice report's (`perceptlab analyze SLUG --format json`)
at the text's rounding; a QUEST+ procedure described by its own rules; the Results module's
docstring examples."""

from __future__ import annotations

import asyncio
import json
import re

import pytest
from helpers.observers import small_demo
from helpers.paths import EXPERIMENTS
from helpers.servers import bots_server
from perceptlab.server.data.methods import gathered, written
from perceptlab.server.design.schema import Design
from perceptlab.server.planning.bots import simulate
from perceptlab.server.planning.choice_analysis import analysed, report_json
from perceptlab.server.store.db import make_engine, make_sessionmaker

NUMBER = r"-?\d*\.?\d+"
POOLED = re.compile(
    rf"^- profile (?P<level>\w+): threshold = (?P<threshold>{NUMBER}), 95 % CI "
    rf"\[(?P<low>{NUMBER}), (?P<high>{NUMBER})\], slope = (?P<slope>{NUMBER}) "
    rf"\((?P<trials>\d+) trials\)$",
    re.M,
)
ORDER = re.compile(
    rf"chosen on (?P<k>\d+) of (?P<n>\d+) trials \(proportion (?P<prop>{NUMBER}), 95 % CI "
    rf"\[(?P<low>{NUMBER}), (?P<high>{NUMBER})\]\), exact binomial \*?p\*? (?P<rel>[<=]) "
    rf"(?P<p>{NUMBER})"
)


def _close(printed: str, value: float, decimals: int) -> bool:
    return abs(float(printed) - value) <= 0.5 * 10**-decimals + 1e-9


@pytest.mark.slow
def test_the_2afc_design_s_results_are_the_choice_report_s(tmp_path, sqlite_url):
    design_file = small_demo(tmp_path / "experiments")
    with bots_server(sqlite_url, design_file.parent) as server:
        summary = asyncio.run(
            simulate(server.url, "blink-duration-2afc", 20, 10, seed=5, design_file=design_file)
        )
    assert summary["errors"] == [] and summary["completed"] == 20
    with make_sessionmaker(make_engine(sqlite_url))() as session:
        facts = gathered(session, "blink-duration-2afc")
    result = analysed(facts.design, facts.screened.data, n_boot=200)  # the report's tables
    methods = written(facts, result)
    report = json.loads(report_json(result, facts.screened.excluded))

    pooled = {r["profile"]: r for r in report["thresholds"] if r["participant"] == "pooled"}
    shown = {m["level"]: m.groupdict() for m in POOLED.finditer(methods)}
    assert set(shown) == set(pooled) == {"model", "SL"}
    for level, row in pooled.items():
        printed = shown[level]
        assert _close(printed["threshold"], row["threshold"], 2), (printed, row)
        assert _close(printed["low"], row["threshold_ci_low"], 2)
        assert _close(printed["high"], row["threshold_ci_high"], 2)
        assert _close(printed["slope"], row["slope"], 2)
        assert int(printed["trials"]) == row["n_trials"]
    order = ORDER.search(methods.replace("*", ""))
    assert order is not None, methods
    bias = report["order_bias"]
    assert (int(order["k"]), int(order["n"])) == (bias["k"], bias["n"])
    assert _close(order["prop"], bias["proportion"], 3)
    assert _close(order["low"], bias["ci_low"], 3) and _close(order["high"], bias["ci_high"], 3)
    if order["rel"] == "<":
        assert bias["p"] < 0.001
    else:
        assert _close(order["p"], bias["p"], 3)
    # what was run: the staircases, the sequential pair, the preregistration state
    assert "2AFC" not in methods or "staircase" in methods
    assert "1-down-1-up staircase from x = 8.0" in methods
    assert "one after the other, 600 ms of blank between them" in methods
    assert "20 people started the study" in methods and "20 completed it" in methods
    assert "simulated participants" in methods  # the bots are said to be bots
    assert "The analysis includes 20 participants" in methods


def test_a_quest_procedure_is_described_by_its_own_rules():
    import yaml
    from perceptlab.server.data.methods_text import _adaptive_stimuli

    raw = yaml.safe_load((EXPERIMENTS / "blink-duration-2afc.yaml").read_text())
    staircase = raw["adaptive"]["procedures"][0]
    for key in ("start", "up", "down", "steps"):
        staircase.pop(key)
    staircase.update(
        method="quest",
        thresholds={"from": 8, "to": 12, "step": 0.5},
        slopes=[0.5, 1, 2],
        stop={"trials": 30, "sd": 0.3},
    )
    raw["adaptive"]["procedures"] = [staircase]
    text = _adaptive_stimuli(Design.model_validate(raw), "blinks")
    assert "model-from-short (profile = model; QUEST+" in text
    assert "stopping at posterior SD 0.30 or 30 trials" in text


def test_the_results_module_s_examples():
    """The docstring examples of methods_results (contrasts in words); the libraries' own are
    run by tests/test_doctests.py, which walks analysis and stimuli only."""
    import doctest

    from perceptlab.server.data import methods_results

    outcome = doctest.testmod(methods_results)
    assert outcome.attempted == 2 and outcome.failed == 0
