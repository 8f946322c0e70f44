"""The export's choice columns of one trial: first/second by order, chosen by the position
answered, yes by the procedure's yes_when, levels by the compared factor."""

from __future__ import annotations

import pytest
from perceptlab.server.data.export import column_docs
from perceptlab.server.data.export_choice import CHOICE, ChoiceKeys, choice_values, shown_values
from perceptlab.server.design.pair_checks import EXPORT_COLUMNS
from perceptlab.server.design.schema import Design
from perceptlab.server.store.models import Trial

PROCEDURE = {
    "name": "model-up",
    "method": "staircase",
    "parameter": "duration_frames",
    "grid": {"from": 7, "to": 13, "step": 0.5},
    "alternatives": [
        {"name": "shorter", "offset": -1, "make": {"model": "blink", "profile": "model"}},
        {"name": "longer", "offset": 1, "make": {"model": "blink", "profile": "model"}},
    ],
    "yes_when": "shorter",
    "start": 10,
    "steps": [1, 0.5],
    "stop": {"trials": 14, "reversals": 6},
}
DESIGN = Design.model_validate(
    {
        "slug": "both",
        "title": "both",
        "trial": "choice",
        "pairs": {"compare": "profile"},
        "adaptive": {"procedures": [PROCEDURE]},
        "factors": [{"name": "profile", "levels": ["model", "SL"]}],
        "stimuli": [
            {"id": "m", "file": "m.mp4", "levels": {"profile": "model"}},
            {"id": "s", "file": "s.mp4", "levels": {"profile": "SL"}},
        ],
    }
)
KEYS = ChoiceKeys.of(DESIGN)


def pair_trial(order: str) -> Trial:
    alternatives = [
        {"name": i, "file": f"{i}.mp4", "stimulus": i, "make": None} for i in ("m", "s")
    ]
    return Trial(stimulus="m~s", levels={}, alternatives=alternatives, order=order)


def procedure_trial(order: str, x: float = 9.5) -> Trial:
    alternatives = [
        {"name": name, "file": f"adaptive/{name}.mp4", "stimulus": None, "make": {"d": x + o}}
        for name, o in (("shorter", -1), ("longer", 1))
    ]
    return Trial(
        stimulus="model-up", levels={"profile": "model"}, alternatives=alternatives,
        order=order, procedure="model-up", x=x,
    )  # fmt: skip


@pytest.mark.parametrize(
    ("order", "value", "first", "chosen", "chosen_level", "unchosen_level"),
    [
        ("ab", 1, "m", "m", "model", "SL"),
        ("ab", 2, "m", "s", "SL", "model"),
        ("ba", 1, "s", "s", "SL", "model"),
        ("ba", 2, "s", "m", "model", "SL"),
    ],
)
def test_a_pair_names_its_stimuli_and_their_compared_levels(
    order, value, first, chosen, chosen_level, unchosen_level
):
    row = choice_values(pair_trial(order), value, KEYS)
    assert list(row) == list(CHOICE)
    second = ({"m", "s"} - {first}).pop()
    assert (row["trial_type"], row["first"], row["second"], row["order"]) == (
        "choice",
        first,
        second,
        order,
    )
    assert (row["chosen"], row["unchosen"]) == (chosen, ({"m", "s"} - {chosen}).pop())
    assert (row["chosen_level"], row["unchosen_level"]) == (chosen_level, unchosen_level)
    assert row["procedure"] is None and row["x"] is None and row["yes"] is None


@pytest.mark.parametrize(
    ("order", "value", "chosen", "yes"),
    [
        ("ab", 1, "shorter", 1),
        ("ab", 2, "longer", 0),
        ("ba", 1, "longer", 0),
        ("ba", 2, "shorter", 1),
    ],
)
def test_a_procedures_trial_says_yes_when_its_yes_when_is_chosen(order, value, chosen, yes):
    row = choice_values(procedure_trial(order), value, KEYS)
    assert row["chosen"] == chosen and row["yes"] == yes
    assert (row["procedure"], row["x"]) == ("model-up", 9.5)
    assert row["first"] == ("shorter" if order == "ab" else "longer")
    assert row["chosen_level"] is None and row["unchosen_level"] is None  # no compared factor


def test_a_rating_trial_has_only_its_type():
    trial = Trial(stimulus="m", levels={"profile": "model"})
    assert choice_values(trial, 5, KEYS) == {**dict.fromkeys(CHOICE), "trial_type": "rating"}
    assert shown_values(trial)["trial_type"] == "rating"


def test_each_choice_column_is_documented_once_in_the_export_order():
    docs = column_docs(["profile"], choice=True)
    names = list(docs)
    start = names.index("catch") + 1
    assert names[start : start + len(CHOICE)] == list(CHOICE)
    assert names[start + len(CHOICE)] == "profile"
    assert all(docs[name] for name in CHOICE)
    assert not set(CHOICE) & set(column_docs(["profile"]))  # a rating export has none


def test_the_design_checks_know_the_choice_columns():
    assert EXPORT_COLUMNS == tuple(CHOICE)
