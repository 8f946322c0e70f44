"""Screening participants by the design's exclusion rules before an analysis.

Nothing is deleted: the rules pick the rows the analysis uses and report who was left out and
why. Practice and catch trials are never analysed themselves.
"""

from __future__ import annotations

import statistics
from dataclasses import dataclass

import pandas as pd
from perceptlab.server.data.export import export_rows, latest_design
from perceptlab.server.design.schema import CatchTrial, Design, Exclusions
from perceptlab.server.review.decisions import decisions_of
from perceptlab.server.store.models import Experiment, ExperimentVersion, Participant
from sqlalchemy import select
from sqlalchemy.orm import Session


@dataclass
class Screened:
    design: Design
    data: pd.DataFrame  # main trials of the participants kept
    excluded: list[dict]  # {"participant", "reason"}


def screened_data(session: Session, slug: str, *, include_pilot: bool = False) -> Screened:
    """The experiment's analysable responses under its newest design's exclusion rules and the
    experimenter's decisions (`decisions.py`); pilot sessions only with `include_pilot`."""
    design = latest_design(session, slug)
    columns, rows = export_rows(session, slug, include_pilot=include_pilot)
    rules = design.analysis.exclusions if design.analysis else Exclusions()
    people = _participants(session, slug, include_pilot)
    decisions = decisions_of(session, slug)
    by_participant: dict[int, list[dict]] = {}
    for row in rows:
        by_participant.setdefault(row["participant"], []).append(row)
    # Each participant's catch trials are those of the version they ran: a catch trial removed
    # (or changed) later still judges the sessions that saw it.
    answers = catch_answers(session, slug)
    excluded: list[dict] = []
    devices: dict[str, int] = {}
    for number in sorted(people):
        reasons = _reasons(people[number], by_participant.get(number, []), rules, answers, devices)
        decision = decisions.get(number)
        if decision is not None and decision.decision == "include":
            reasons = []  # the experimenter has looked and keeps them
        elif decision is not None:
            reasons = [f"excluded by the experimenter: {decision.reason}"]
        if reasons:
            excluded.append({"participant": number, "reason": "; ".join(reasons)})
    left_out = {entry["participant"] for entry in excluded}
    kept = [
        row
        for row in rows
        if row["participant"] not in left_out and not row["practice"] and not row["catch"]
    ]
    return Screened(design, pd.DataFrame(kept, columns=columns), excluded)


def catch_answers(session: Session, slug: str) -> dict[tuple[int, str], CatchTrial]:
    """(version number, catch stimulus id) -> the catch trial, over every stored version."""
    versions = session.execute(
        select(ExperimentVersion.number, ExperimentVersion.design)
        .join(Experiment)
        .where(Experiment.slug == slug)
    )
    return {
        (number, catch.id): catch
        for number, stored in versions
        for catch in Design.model_validate(stored).catch_trials
    }


def _participants(session: Session, slug: str, include_pilot: bool) -> dict[int, Participant]:
    query = (
        select(Participant).join(ExperimentVersion).join(Experiment).where(Experiment.slug == slug)
    )
    if not include_pilot:  # left out as the export leaves them out: not even listed
        query = query.where(Participant.pilot.is_(False))
    return {participant.id: participant for participant in session.scalars(query)}


def _reasons(participant, rows, rules: Exclusions, answers, devices: dict) -> list[str]:
    reasons = []
    main = [row for row in rows if not row["practice"] and not row["catch"]]
    if rules.completed_only and participant.completed_at is None:
        reasons.append("session not completed")
    if rules.max_failed_catch is not None:
        caught = [(row, answers.get((row["version"], row["stimulus"]))) for row in rows]
        failed = sum(
            1
            for row, catch in caught
            if row["catch"]
            and catch is not None
            and abs(row["response"] - catch.answer) > catch.tolerance
        )
        if failed > rules.max_failed_catch:
            reasons.append(f"failed {failed} catch trial(s)")
    if rules.require_played and any(row["rating_enabled_at"] is None for row in main):
        reasons.append("rated a clip that had not played to its end")
    if rules.min_median_rt_ms is not None and main:
        median = statistics.median(row["rt_ms"] for row in main)
        if median < rules.min_median_rt_ms:
            reasons.append(f"median rt {median:.0f} ms is below {rules.min_median_rt_ms:.0f} ms")
    if rules.zero_variance and len(main) > 1 and len({row["response"] for row in main}) == 1:
        reasons.append("the same rating on every trial")
    if rules.same_device and participant.device:
        first = devices.setdefault(participant.device, participant.id)
        if first != participant.id:
            reasons.append(f"same device as participant {first}")
    return reasons
