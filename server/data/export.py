"""Tidy long-format export: one row per response.

The columns, in order: the trial's (:data:`LEADING`), one per factor holding the trial's level,
then the response's own (:data:`~perceptlab.server.schemas.RECORDED`, declared once in
:class:`~perceptlab.server.schemas.ResponseCreate`) and `received_at`, then the session's
(:data:`SESSION`) and one per panel parameter of the experiment's recruitment (e.g.
`PROLIFIC_PID`, `STUDY_ID`, `SESSION_ID`). An experiment with choice trials has the columns of
:data:`~perceptlab.server.data.export_choice.CHOICE` after the trial's. :func:`column_docs`
documents each column; ``perceptlab export --columns`` prints them.
"""

from __future__ import annotations

import json
from datetime import UTC, datetime

from perceptlab.server.data.export_choice import CHOICE, ChoiceKeys, choice_values
from perceptlab.server.design.schema import Design
from perceptlab.server.panels.protocols import listed_params
from perceptlab.server.review.decisions import decisions_of
from perceptlab.server.schemas import RECORDED, ResponseCreate
from perceptlab.server.store.models import (
    Decision,
    Experiment,
    ExperimentVersion,
    Participant,
    Response,
    Trial,
)
from sqlalchemy import select
from sqlalchemy.orm import Session

LEADING: dict[str, str] = {
    "experiment": "the design's slug",
    "version": "the design version the participant ran (1, 2, ...)",
    "participant": "the participant's number (unique across all experiments)",
    "client_id": "the id the browser or panel gave (e.g. a panel's participant id)",
    "trial": "the trial's index in the participant's schedule (0-based, practice first)",
    "block": "the block number (0 = practice, then 1, 2, ... in presentation order)",
    "practice": "true for practice trials",
    "stimulus": "the stimulus id",
    "catch": "true for catch trials (a clip with an instructed answer)",
}
EXPORTED_AS = {"value": "response"}  # the table's column -> the export's (the analysis's dv)
# `scales` holds several scales' ratings: each is its own column, named as its scale, after
# `response` (see :func:`scale_names`), and `scales` itself is no column.
SPREAD = "scales"
RECEIVED = {"received_at": "the server's clock when the response was stored, UTC ISO-8601"}
SESSION: dict[str, str] = {
    "completion_code": "the session's code, shown at its end (empty until completed); not "
    "shown when the design's quality rules held it back",
    "held_reason": "why the design's quality rules held the session's code back (empty: it "
    "was given); an include decision releases it",
    "completed_at": "when the session was completed (server clock, UTC), empty if not",
    "session_s": "seconds from the start to the completion (server clock)",
    "min_session_s": "seconds the session's clips take to play once each: a completed "
    "session much shorter than this did not play them",
    "pilot": "true for a pilot session (counted in no quota or cell balance; exported only "
    "with --include-pilot)",
    "simulated": "true for a bot's session (perceptlab simulate): not in the dashboard's timing",
    "withdrawn_at": "when the participant stopped and withdrew (kept under `withdrawal: keep`; "
    "under `delete` nothing of the session is left)",
    "same_browser_as": "the earlier participant who started in the same browser under "
    "another id, if any",
    "decision": "the experimenter's include or exclude of the participant (empty: the design's "
    "exclusion rules decide)",
    "decision_reason": "the reason the experimenter gave for the decision",
}
TRAILING = [
    *(EXPORTED_AS.get(name, name) for name in RECORDED if name != SPREAD),
    *RECEIVED,
    *SESSION,
]
SCALE_DOC = ResponseCreate.model_fields[SPREAD].description or ""


def _scale_doc(name: str) -> str:
    return f"{SCALE_DOC} ('{name}')"


def column_docs(
    factors: list[str] = (),
    panel: list[str] = (),
    scales: list[str] = (),
    choice: bool = False,
) -> dict[str, str]:
    """Each export column and what it holds, in the export's order (`choice`: with the
    columns of choice trials)."""
    recorded: dict[str, str] = {}
    for name in RECORDED:
        if name == SPREAD:
            recorded.update({scale: _scale_doc(scale) for scale in scales})
        else:
            column = EXPORTED_AS.get(name, name)
            recorded[column] = ResponseCreate.model_fields[name].description or ""
    levels = {name: "the trial's level of this factor" for name in factors}
    params = {name: "the panel's URL parameter of this name" for name in panel}
    trial = {**LEADING, **(CHOICE if choice else {})}
    return {**trial, **levels, **recorded, **RECEIVED, **SESSION, **params}


def describe(columns: list[str]) -> dict[str, str]:
    """:func:`column_docs` for the columns of one export (with its factors, scales and panel
    names)."""
    choice = next(iter(CHOICE)) in columns
    first = len(LEADING) + (len(CHOICE) if choice else 0)
    response, after = columns.index("response"), columns.index(TRAILING[1])
    factors, scales = columns[first:response], columns[response + 1 : after]
    return column_docs(factors, columns[after + len(TRAILING) - 1 :], scales, choice)


def export_rows(
    session: Session, slug: str, *, include_pilot: bool = False
) -> tuple[list[str], list[dict]]:
    """The columns and rows of an experiment's responses, ordered by participant and trial.
    Pilot sessions are left out unless `include_pilot`."""
    experiment = session.scalar(select(Experiment).where(Experiment.slug == slug))
    if experiment is None:
        raise ValueError(f"slug: no experiment '{slug}' in the database")
    factors, panel, scales, choice = _factor_and_panel_names(session, experiment.id)
    # The version's number and scale, not the whole stored design: one JSON decode per
    # version rather than per row. A choice is a position, 1 or 2: a Likert point.
    likert: dict[int, bool] = {}
    keys: dict[int, ChoiceKeys] = {}
    for version_id, design in session.execute(
        select(ExperimentVersion.id, ExperimentVersion.design).where(
            ExperimentVersion.experiment_id == experiment.id
        )
    ):
        if design.get("trial") == "choice":
            likert[version_id] = True
            keys[version_id] = ChoiceKeys.of(Design.model_validate(design))
        else:
            likert[version_id] = (design["scale"] or design["scales"][0])["type"] == "likert"
    query = (
        select(Response, Trial, Participant, ExperimentVersion.id, ExperimentVersion.number)
        .join(Trial, Response.trial_id == Trial.id)
        .join(Participant, Trial.participant_id == Participant.id)
        .join(ExperimentVersion, Participant.version_id == ExperimentVersion.id)
        .where(ExperimentVersion.experiment_id == experiment.id)
        .order_by(Participant.id, Trial.index)
    )
    if not include_pilot:
        query = query.where(Participant.pilot.is_(False))
    decisions = decisions_of(session, slug)
    rows = []
    for response, trial, participant, version_id, number in session.execute(query):
        row = {
            "experiment": slug,
            "version": number,
            "participant": participant.id,
            "client_id": participant.client_id,
            "trial": trial.index,
            "block": trial.block,
            "practice": trial.practice,
            "stimulus": trial.stimulus,
            "catch": trial.catch,
        }
        if choice:
            row.update(choice_values(trial, response.value, keys.get(version_id, ChoiceKeys())))
        row.update({name: trial.levels.get(name) for name in factors})
        given = response.scales or {}
        row.update({name: given.get(name) for name in scales})
        for name in (*RECORDED, *RECEIVED):
            if name == SPREAD:
                continue
            value = getattr(response, name)
            row[EXPORTED_AS.get(name, name)] = (
                iso_utc(value) if isinstance(value, datetime) else value
            )
        if likert[version_id]:  # stored as a float column; a point is an int
            row["response"] = int(row["response"])
        row.update(session_columns(participant, decisions.get(participant.id)))
        row.update({name: participant.panel.get(name) for name in panel})
        rows.append(row)
    trial_columns = [*LEADING, *(CHOICE if choice else [])]
    return [*trial_columns, *factors, TRAILING[0], *scales, *TRAILING[1:], *panel], rows


def session_columns(participant: Participant, decision: Decision | None = None) -> dict:
    done = participant.completed_at
    return {
        "completion_code": participant.completion_code if done else None,
        "held_reason": participant.held_reason,
        "completed_at": iso_utc(done),
        "session_s": round((done - participant.started_at).total_seconds(), 1) if done else None,
        "min_session_s": None
        if participant.min_seconds is None
        else round(participant.min_seconds, 1),
        "pilot": participant.pilot,
        "simulated": participant.simulated,
        "withdrawn_at": iso_utc(participant.withdrawn_at),
        "same_browser_as": participant.same_browser_as,
        "decision": decision.decision if decision else None,
        "decision_reason": decision.reason if decision else None,
    }


def latest_design(session: Session, slug: str) -> Design:
    """The design of an experiment's newest stored version."""
    design = session.scalar(
        select(ExperimentVersion.design)
        .join(Experiment, ExperimentVersion.experiment_id == Experiment.id)
        .where(Experiment.slug == slug)
        .order_by(ExperimentVersion.number.desc())
    )
    if design is None:
        raise ValueError(f"slug: no experiment '{slug}' in the database")
    return Design.model_validate(design)


def _factor_and_panel_names(
    session: Session, experiment_id: int
) -> tuple[list[str], list[str], list[str], bool]:
    """The factors, the panel parameters and the named scales of every version, newest first
    (a scale's name is never a factor's: `checks.py`), and whether any version has choice
    trials."""
    factors: list[str] = []
    panel: list[str] = []
    scales: list[str] = []
    designs = [
        Design.model_validate(data)
        for data in session.scalars(
            select(ExperimentVersion.design)
            .where(ExperimentVersion.experiment_id == experiment_id)
            .order_by(ExperimentVersion.number.desc())
        )
    ]
    choice = any(design.trial == "choice" for design in designs)
    taken = [*LEADING, *TRAILING, *(CHOICE if choice else [])]
    for design in designs:
        for factor in design.factors:
            if factor.name not in factors and factor.name not in taken:
                factors.append(factor.name)
        for scale in design.scales or []:
            if scale.name not in scales and scale.name not in taken:
                scales.append(scale.name)
        for name in listed_params(design):
            if name not in panel and name not in [*taken, *factors]:
                panel.append(name)
    return factors, panel, scales, choice


def iso_utc(moment: datetime | None) -> str | None:
    if moment is None:
        return None
    return moment.astimezone(UTC).isoformat(timespec="milliseconds").replace("+00:00", "Z")


def to_json(columns: list[str], rows: list[dict]) -> str:
    return json.dumps({"columns": columns, "rows": rows}, indent=1)
