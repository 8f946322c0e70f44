"""One participant's page on the dashboard (`GET /admin/e/{slug}/participants/{number}`): their
ratings by condition, their response times and every flag on them, which is how an
experimenter tells a bot or a straight-liner from a person.

The flags are the ones the rest of the dashboard shows, from where they are decided: the
quality rules' held reason (`Participant.held_reason`), a session faster than its clips and
the same browser under another id (`codes.session_flags`), why the analysis leaves them out
(`exclusions.py`), and the experimenter's decision.
"""

from __future__ import annotations

import statistics
from dataclasses import dataclass, field
from datetime import UTC, datetime
from itertools import product

from perceptlab.server.data.codes import session_flags
from perceptlab.server.design.schema import Design
from perceptlab.server.panels.protocols import panel_params
from perceptlab.server.participation.assignment import last_activity, status
from perceptlab.server.review.decisions import decisions_of
from perceptlab.server.review.exclusions import screened_data
from perceptlab.server.store.models import (
    Experiment,
    ExperimentVersion,
    Participant,
    Response,
    Trial,
    utcnow,
)
from sqlalchemy import select
from sqlalchemy.orm import Session


@dataclass
class ParticipantView:
    number: int
    design: Design  # the version they ran
    facts: list[tuple[str, str]]  # (what, value), in the page's order
    flags: list[str]
    trials: list[dict]  # each answered trial: index, stimulus, condition, kind, rating, rt_ms
    condition: str  # what a condition is made of: the within factors' names
    by_condition: dict[str, list[float]] = field(default_factory=dict)  # main trials' ratings


def when(moment: datetime | None) -> str:
    """A time as the page writes every time: `2026-12-24 01:35:57 UTC`."""
    return "–" if moment is None else moment.astimezone(UTC).strftime("%Y-%m-%d %H:%M:%S UTC")


def participant_view(session: Session, slug: str, number: int) -> ParticipantView:
    """What the page of participant `number` of experiment `slug` shows; ValueError
    ("participant: ...") when the experiment has no such participant."""
    found = session.execute(
        select(Participant, ExperimentVersion)
        .join(ExperimentVersion, Participant.version_id == ExperimentVersion.id)
        .join(Experiment, ExperimentVersion.experiment_id == Experiment.id)
        .where(Experiment.slug == slug, Participant.id == number)
    ).one_or_none()
    if found is None:
        raise ValueError(f"participant: experiment '{slug}' has no participant {number}")
    participant, version = found
    design = Design.model_validate(version.design)
    answered = session.execute(
        select(Trial, Response)
        .join(Response, Response.trial_id == Trial.id)
        .where(Trial.participant_id == number)
        .order_by(Trial.index)
    ).all()
    within = [factor.name for factor in design.within]
    trials: list[dict] = []
    # the conditions in the design's order (the first factor's levels varying slowest)
    by_condition: dict[str, list[float]] = {
        ", ".join(combination) or "all": []
        for combination in product(*(factor.levels for factor in design.within))
    }
    for trial, response in answered:
        levels = [trial.levels.get(f) for f in within]
        named = all(level is not None for level in levels)  # a practice clip may have none
        condition = (", ".join(str(level) for level in levels) or "all") if named else "–"
        kind = "practice" if trial.practice else "catch" if trial.catch else "main"
        trials.append(
            {
                "index": trial.index,
                "stimulus": trial.stimulus,
                "condition": condition,
                "kind": kind,
                "rating": response.value,
                "rt_ms": response.rt_ms,
            }
        )
        if kind == "main":
            by_condition.setdefault(condition, []).append(response.value)
    by_condition = {name: values for name, values in by_condition.items() if values}
    return ParticipantView(
        number,
        design,
        _facts(session, participant, version, design, trials),
        _flags(session, slug, participant),
        trials,
        ", ".join(within) or "condition",
        by_condition,
    )


def _facts(session, participant: Participant, version, design: Design, trials) -> list:
    done = participant.completed_at
    id_param = panel_params(design)[0]
    main_rts = [t["rt_ms"] for t in trials if t["kind"] == "main"]
    active = last_activity(session, [participant.id]).get(participant.id)
    state = status(design, participant.started_at, done, active, utcnow())
    facts = [
        ("status", "withdrawn" if participant.withdrawn_at else state.replace("_", " ")),
        ("design version", str(version.number)),
        ("between cell", ", ".join(f"{k}={v}" for k, v in participant.between.items()) or "–"),
        ("started", when(participant.started_at)),
        ("completed", when(done)),
        ("answered", f"{len(trials)} trials"),
        ("median rt of main trials", f"{statistics.median(main_rts):.0f} ms" if main_rts else "–"),
    ]
    if done is not None:
        took = (done - participant.started_at).total_seconds()
        least = (
            f" (its clips play in {participant.min_seconds:.0f} s)"
            if participant.min_seconds
            else ""
        )
        facts.append(("session time", f"{took:.0f} s{least}"))
    if id_param:
        facts.append((f"panel id ({id_param})", participant.panel.get(id_param, "") or "–"))
    facts.append(("completion code", participant.completion_code or "–"))
    facts.append(("device", participant.device_class or "–"))
    return facts


def _flags(session: Session, slug: str, participant: Participant) -> list[str]:
    flags = ["pilot"] if participant.pilot else []
    flags += session_flags(participant)
    if participant.held_reason:
        flags.append(f"code held back: {participant.held_reason}")
    excluded = {
        entry["participant"]: entry["reason"]
        for entry in screened_data(session, slug, include_pilot=True).excluded
    }
    decision = decisions_of(session, slug).get(participant.id)
    if participant.id in excluded and decision is None:  # a decision's reason says it all
        flags.append(f"left out of the analysis: {excluded[participant.id]}")
    if decision is not None:
        flags.append(f"decision: {decision.decision} ({decision.reason})")
    return flags
