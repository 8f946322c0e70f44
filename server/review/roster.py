"""The dashboard's live table: one row per participant of an experiment.

Each row says when the session started and was last seen (its page's heartbeat, or its latest
answer or event), how far it got, whether it completed, withdrew, or is excluded from the
analysis and why (the design's rules or the experimenter's decision), its panel ids, its
completion code and, if the design's `quality:` rules hold that code back, why (`held`; an
*include* decision releases it). Pilot sessions are rows too, marked, and the dashboard shows
them apart.

The dashboard polls :func:`roster` with the `stamp` of the rows it shows; while nothing that
the rows are made of has changed, the answer is only the stamp (one aggregate query). Whether
the analysis keeps a participant needs the whole data set (`exclusions.py`), so in a running
study it is worked out at most every `EXCLUSIONS_MAX_AGE_S` per process, and at once after a
decision.
"""

from __future__ import annotations

import time

from perceptlab.server.catalog.registry import Registry
from perceptlab.server.data.export import iso_utc
from perceptlab.server.panels.protocols import listed_params, panel_params
from perceptlab.server.participation.assignment import last_activity, status
from perceptlab.server.participation.recruiting import recruiting_state
from perceptlab.server.review.decisions import decisions_of
from perceptlab.server.review.exclusions import screened_data
from perceptlab.server.review.quality import quality
from perceptlab.server.store.models import (
    Decision,
    Event,
    Experiment,
    ExperimentVersion,
    Participant,
    Response,
    Trial,
    utcnow,
)
from sqlalchemy import func, select
from sqlalchemy.orm import Session

EXCLUSIONS_MAX_AGE_S = 5.0
# (database URL, slug) -> (the decisions' state, when, participant -> reason)
_EXCLUSIONS: dict[tuple[str, str], tuple[tuple, float, dict[int, str]]] = {}


def roster(session: Session, registry: Registry, slug: str, since: str | None = None) -> dict:
    """`{"stamp", "recruiting", "rows", "quality"}` (the pictures' figures, `quality.py`), or
    only `{"stamp", "unchanged": True}` when `since` is the current stamp."""
    experiment_id = session.scalar(select(Experiment.id).where(Experiment.slug == slug))
    if experiment_id is None:
        raise ValueError(f"slug: no experiment '{slug}' in the database")
    stamp = change_stamp(session, experiment_id)
    if since == stamp:
        return {"stamp": stamp, "unchanged": True}
    served = registry.get(slug)
    return {
        "stamp": stamp,
        "recruiting": recruiting_state(session, experiment_id),
        "rows": rows(session, registry, slug, experiment_id),
        "quality": quality(session, served, experiment_id) if served else None,
    }


def change_stamp(session: Session, experiment_id: int) -> str:
    """Changes whenever a row could: a start, an answer, an event, a beat, a completion, a
    decision, a change of recruiting, and every minute (a quiet session drops out in time)."""
    of_experiment = (
        select(Participant.id)
        .join(ExperimentVersion)
        .where(ExperimentVersion.experiment_id == experiment_id)
    )
    mine = Participant.id.in_(of_experiment)
    figures = session.execute(
        select(
            *(
                select(value).where(mine).scalar_subquery()
                for value in (
                    func.count(Participant.id),
                    func.count(Participant.completed_at),
                    func.max(Participant.last_seen_at),
                )
            ),
            *(
                select(value).where(model.participant_id.in_(of_experiment)).scalar_subquery()
                for model, value in (
                    (Response, func.max(Response.id)),
                    (Event, func.max(Event.id)),
                    (Decision, func.count(Decision.participant_id)),
                    (Decision, func.max(Decision.decided_at)),
                )
            ),
            select(Experiment.recruiting).where(Experiment.id == experiment_id).scalar_subquery(),
        )
    ).one()
    minute = int(utcnow().timestamp() // 60)
    return "|".join(str(value) for value in (*figures, minute))


def rows(session: Session, registry: Registry, slug: str, experiment_id: int) -> list[dict]:
    participants = session.scalars(
        select(Participant)
        .join(ExperimentVersion)
        .where(ExperimentVersion.experiment_id == experiment_id)
        .order_by(Participant.id)
    ).all()
    ids = [p.id for p in participants]
    progress = _progress(session, ids)
    active = last_activity(session, ids)
    decisions = decisions_of(session, slug)
    excluded = _exclusions(session, slug, decisions)
    now = utcnow()
    table = []
    for participant in participants:
        design = registry.design_of(participant.version_id, session)
        answered, trials = progress.get(participant.id, (0, 0))
        seen = [t for t in (participant.last_seen_at, active.get(participant.id)) if t]
        id_param = panel_params(design)[0]
        decision = decisions.get(participant.id)
        done = participant.completed_at
        table.append(
            {
                "participant": participant.id,
                "version": participant.version.number,
                "between": participant.between,
                "pilot": participant.pilot,
                "panel_id": participant.panel.get(id_param, "") if id_param else "",
                "panel": {
                    name: participant.panel.get(name, "")
                    for name in listed_params(design)
                    if name != id_param
                },
                "started_at": iso_utc(participant.started_at),
                "last_seen_at": iso_utc(max(seen)) if seen else None,
                "answered": answered,
                "trials": trials,
                "status": status(
                    design, participant.started_at, done, active.get(participant.id), now
                ),
                "completed_at": iso_utc(done),
                "withdrawn_at": iso_utc(participant.withdrawn_at),
                "excluded": participant.id in excluded,
                "exclusion_reason": excluded.get(participant.id, ""),
                "decision": decision.decision if decision else None,
                "decision_reason": decision.reason if decision else "",
                "completion_code": participant.completion_code if done else None,
                "held": participant.held_reason or "",
                # the participant's own page: ratings by condition, rt, flags
                "participant_url": f"/admin/e/{slug}/participants/{participant.id}",
            }
        )
    return table


def _exclusions(session: Session, slug: str, decisions: dict) -> dict[int, str]:
    """Participant -> why the analysis leaves them out (pilots judged as with --include-pilot)."""
    key = (session.get_bind().url.render_as_string(hide_password=False), slug)
    decided = tuple(sorted((n, d.decision, d.reason) for n, d in decisions.items()))
    cached = _EXCLUSIONS.get(key)
    if cached and cached[0] == decided and time.monotonic() - cached[1] < EXCLUSIONS_MAX_AGE_S:
        return cached[2]
    excluded = {
        entry["participant"]: entry["reason"]
        for entry in screened_data(session, slug, include_pilot=True).excluded
    }
    _EXCLUSIONS[key] = (decided, time.monotonic(), excluded)
    return excluded


def _progress(session: Session, ids: list[int]) -> dict[int, tuple[int, int]]:
    """Participant -> (trials answered, trials in the schedule)."""
    if not ids:
        return {}
    rows = session.execute(
        select(Trial.participant_id, func.count(Response.id), func.count(Trial.id))
        .outerjoin(Response, Response.trial_id == Trial.id)
        .where(Trial.participant_id.in_(ids))
        .group_by(Trial.participant_id)
    )
    return {participant: (answered, total) for participant, answered, total in rows}
