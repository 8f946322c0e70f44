"""The `simulate:` model's generator (`server/planning/simulated_ratings.py`), shared by the bots
and `perceptlab power`: a trial's expected rating, and values put on the scale."""

from __future__ import annotations

import random
import statistics

import pytest
from perceptlab.server.design.schema import Design
from perceptlab.server.planning.simulated_ratings import RatingModel, on_scale, ratings, slots

BASE = {
    "slug": "gen",
    "title": "Generator",
    "factors": [
        {"name": "a", "levels": ["a1", "a2"]},
        {"name": "b", "levels": ["b1", "b2"], "type": "between"},
    ],
    "stimuli": [
        {"id": f"{x}-{y}", "file": f"{x}-{y}.mp4", "levels": {"a": x, "b": y}}
        for x in ("a1", "a2")
        for y in ("b1", "b2")
    ],
    "blocks": {"repetitions": 3},
    "simulate": {
        "intercept": 4,
        "effects": {"a": {"a1": 1}, "b": {"b2": -0.5}, "a:b": {"a1:b2": 0.25}},
        "participant_sd": 0,
        "residual_sd": 0,
    },
}


def _design(**scale) -> Design:
    return Design.model_validate({**BASE, "scale": scale or {"type": "likert", "points": 7}})


def test_a_trials_mean_adds_its_levels_and_their_combinations_offsets():
    model = RatingModel.of(_design())
    assert model.mean({"a": "a1", "b": "b1"}) == 5  # 4 + 1
    assert model.mean({"a": "a2", "b": "b2"}) == 3.5  # 4 - 0.5
    assert model.mean({"a": "a1", "b": "b2"}) == 4.75  # 4 + 1 - 0.5 + 0.25


@pytest.mark.parametrize(
    ("scale", "value", "expected"),
    [
        ({"type": "likert", "points": 5}, 3.49, 3),
        ({"type": "likert", "points": 5}, 3.51, 4),
        ({"type": "likert", "points": 5}, -2.0, 1),
        ({"type": "likert", "points": 5}, 9.0, 5),
        ({"type": "slider", "min": 0, "max": 100, "step": 5}, 42.4, 40),
        ({"type": "slider", "min": 0, "max": 100, "step": 5}, 42.6, 45),
        ({"type": "slider", "min": -10, "max": 10, "step": 3}, 11.0, 8),  # the last step in range
        ({"type": "slider", "min": 0, "max": 100}, -3.0, 0),
    ],
)
def test_values_are_clipped_and_rounded_to_the_scale(scale, value, expected):
    rated = on_scale(_design(**scale), value)
    assert rated == expected and isinstance(rated, int)


def test_a_dataset_balances_between_cells_and_keeps_the_declared_means_without_noise():
    design = _design()
    people = slots(design, 4)
    assert [slot.between["b"] for slot in people] == ["b1", "b2", "b1", "b2"]
    rows = list(ratings(RatingModel.of(design), people, random.Random(1)))
    assert len(rows) == 4 * 2 * 3  # each participant: 2 stimuli of their cell, 3 repetitions
    by_cell = {}
    for row in rows:
        by_cell.setdefault((row["a"], row["b"]), []).append(row["response"])
        assert row["stimulus"] == f"{row['a']}-{row['b']}"
    # without noise each rating is the rounded mean: 5, 4 (b1); round(4.75) = 5, round(3.5) = 4
    assert {cell: set(values) for cell, values in by_cell.items()} == {
        ("a1", "b1"): {5},
        ("a2", "b1"): {4},
        ("a1", "b2"): {5},
        ("a2", "b2"): {4},
    }


def test_the_noise_has_the_declared_sds():
    design = Design.model_validate(
        {
            **BASE,
            "scale": {"type": "slider", "min": -100000, "max": 100000},
            "simulate": {"intercept": 0, "participant_sd": 300, "residual_sd": 100},
        }
    )
    model = RatingModel.of(design)
    rng = random.Random(7)
    intercepts = [model.participant(rng) for _ in range(4000)]
    residuals = [model.rating({}, 0.0, rng) for _ in range(4000)]
    # the SD of 4000 normal draws is within 5 % of sigma with probability > 0.998
    # (its relative SE is 1 / sqrt(2 * 3999) = 1.1 %)
    assert statistics.stdev(intercepts) == pytest.approx(300, rel=0.05)
    assert statistics.stdev(residuals) == pytest.approx(100, rel=0.05)
