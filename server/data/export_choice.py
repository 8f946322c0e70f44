"""The export's columns of choice trials (2AFC): which clip was shown first, which was chosen.

An experiment with choice trials in any version has the columns of :data:`CHOICE` after the
trial's own (`export.py`), in every row (a rating trial's are empty but `trial_type`). A fixed
pair's alternatives are named by their stimulus ids, an adaptive procedure's by their names in
the design. `response` stays the position chosen, 1 (first shown) or 2.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from perceptlab.server.design.schedule import chosen_and_unchosen, shown_alternatives
from perceptlab.server.design.schema import Design
from perceptlab.server.store.models import Trial

CHOICE: dict[str, str] = {
    "trial_type": "rating or choice (two clips, one chosen)",
    "first": "the alternative shown first (a pair's stimulus id, a procedure's alternative name)",
    "second": "the alternative shown second",
    "chosen": "the alternative chosen (response 1: first, 2: second)",
    "unchosen": "the alternative not chosen",
    "order": "ab or ba: whether the design's first alternative (a) was shown first",
    "procedure": "the adaptive procedure that chose the trial (empty for a fixed pair)",
    "x": "the procedure's value of its parameter in this trial",
    "yes": "1 if the chosen alternative is the procedure's yes_when, 0 if not (empty for a "
    "fixed pair)",
    "chosen_level": "the compared factor's level (pairs.compare) of the chosen stimulus",
    "unchosen_level": "the compared factor's level of the stimulus not chosen",
}
SHOWN = ("trial_type", "first", "second", "order", "procedure", "x")  # known before the answer


@dataclass
class ChoiceKeys:
    """What one design version says about its choice trials' alternatives."""

    compare: str | None = None
    levels: dict[str, str] = field(default_factory=dict)  # stimulus id -> compared level
    yes_when: dict[str, str] = field(default_factory=dict)  # procedure -> alternative

    @classmethod
    def of(cls, design: Design) -> ChoiceKeys:
        keys = cls()
        if design.pairs is not None and design.pairs.compare is not None:
            keys.compare = design.pairs.compare
            keys.levels = {
                s.id: s.levels[keys.compare]
                for s in design.every_stimulus
                if keys.compare in s.levels
            }
        for procedure in design.adaptive.procedures if design.adaptive else []:
            keys.yes_when[procedure.name] = procedure.yes_when
        return keys


def has_choice(design: Design) -> bool:
    return design.trial == "choice"


def shown_values(trial: Trial) -> dict:
    """The :data:`SHOWN` columns of a trial (a rating trial's empty but its type)."""
    if trial.alternatives is None:
        return {name: "rating" if name == "trial_type" else None for name in SHOWN}
    first, second = shown_alternatives(trial)
    return {
        "trial_type": "choice",
        "first": first["name"],
        "second": second["name"],
        "order": trial.order,
        "procedure": trial.procedure,
        "x": trial.x,
    }


def choice_values(trial: Trial, value: float, keys: ChoiceKeys) -> dict:
    """Every :data:`CHOICE` column of a response `value` to `trial`."""
    row = dict.fromkeys(CHOICE) | shown_values(trial)
    if trial.alternatives is None or value not in (1, 2):
        return row
    chosen, unchosen = chosen_and_unchosen(trial, value)
    row.update(chosen=chosen["name"], unchosen=unchosen["name"])
    if trial.procedure is not None and trial.procedure in keys.yes_when:
        row["yes"] = int(chosen["name"] == keys.yes_when[trial.procedure])
    elif keys.compare is not None and trial.procedure is None:
        row["chosen_level"] = keys.levels.get(chosen.get("stimulus"))
        row["unchosen_level"] = keys.levels.get(unchosen.get("stimulus"))
    return row
