"""The analysis of a choice design as `perceptlab analyze SLUG` and the dashboard give it
(`planning/choice_analysis.py`): the design's grouping, function and axis passed to the choice
report, the terminal's tables, the JSON and the figures written as PNG files."""

from __future__ import annotations

import json
import random

import pandas as pd
import pytest
from helpers.observers import demo, run_staircases
from perceptlab.server.planning.choice_analysis import (
    analysed,
    prepared,
    report_html,
    report_json,
    report_options,
    report_text,
    write_figures,
)
from perceptlab.server.planning.simulated_choices import ChoiceModel

N_BOOT = 40  # the tables' shape, not the intervals' precision, is under test


@pytest.fixture(scope="module")
def export():
    """Six simulated participants' demo trials, in the export's columns."""
    design = demo()
    model, rng = ChoiceModel.of(design), random.Random(5)
    rows = []
    for number in range(1, 7):
        _, trials = run_staircases(design, model, rng)
        for at, row in enumerate(trials):
            yes_first = rng.random() < 0.5  # the order shown, for the order-bias line
            chosen = "shorter" if row["yes"] else "longer"
            first = chosen if yes_first else ("longer" if chosen == "shorter" else "shorter")
            rows.append(
                {"participant": number, "trial": at, "trial_type": "choice", **row,
                 "first": first, "chosen": chosen, "response": 1 if first == chosen else 2}
            )  # fmt: skip
    return design, pd.DataFrame(rows)


@pytest.fixture(scope="module")
def result(export):
    design, data = export
    return analysed(design, data, n_boot=N_BOOT)


def test_the_design_says_how_the_report_groups_fits_and_draws():
    options = report_options(demo())
    assert options == {
        "factors": ["profile"],
        "group": "profile",  # analysis: within: [profile]
        "function": "logistic",  # the procedures' default function
        "guess": 0.0,
        "lapse": 0.0,
        "parameter": "duration_frames",
        "x_range": (8.0, 12.0),
    }


def test_several_within_factors_group_by_their_combination(export):
    design, data = export
    design = design.model_copy(
        update={"analysis": design.analysis.model_copy(update={"within": ["profile", "site"]})}
    )
    frame = prepared(design, data.assign(site="lab"))
    assert report_options(design)["group"] == "profile:site"
    assert set(frame["profile:site"]) == {"model:lab", "SL:lab"}


@pytest.mark.slow
def test_the_terminal_gets_the_order_bias_and_thresholds_tables(export, result):
    design, _ = export
    text = report_text(design, result, [{"participant": 7, "reason": "did not complete"}])
    assert "Order bias: the first shown chosen on" in text
    table = text.split("Thresholds per participant and profile")[1].split("Excluded")[0]
    lines = table.splitlines()
    assert lines[1].split()[:4] == ["participant", "profile", "n_trials", "threshold"]
    assert [line.split()[0] for line in lines[2:4]] == ["pooled", "pooled"]  # first: the result
    assert {lines[2].split()[1], lines[3].split()[1]} == {"model", "SL"}
    assert len([line for line in lines if line.strip()[:1].isdigit()]) == 12  # 6 x 2 profiles
    assert "  7: did not complete" in text


@pytest.mark.slow
def test_json_and_html_hold_the_same_estimates(export, result):
    design, data = export
    tables = json.loads(report_json(result, []))
    pooled = [row for row in tables["thresholds"] if row["participant"] == "pooled"]
    assert {row["profile"] for row in pooled} == {"model", "SL"}
    page = report_html(design, data, result, n_boot=N_BOOT)
    assert page.startswith("<!doctype html>") and design.title in page
    for row in pooled:  # the page shows the estimates computed once
        assert f"{row['threshold']:.4g}"[:4] in page


def test_the_figures_are_written_as_png_files(result, tmp_path):
    paths = write_figures(result, tmp_path / "figures")
    assert sorted(path.name for path in paths) == ["staircases.png", "thresholds.png"]
    for path in paths:
        assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
