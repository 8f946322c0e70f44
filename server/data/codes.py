"""The completed sessions with their codes: what an experimenter checks on the panel's approval
page (``perceptlab codes SLUG``, and the dashboard).

One row per completed session (pilots left out), oldest completion first: the participant's
number, the panel's id (empty on a link design), the completion code, `completed_at`, the
session's time against the time its clips take to play, any flags, then the panel's other
parameters (e.g. STUDY_ID and SESSION_ID, or assignmentId and hitId). A session the design's
`quality:` rules hold back has no code here (it was given none) and says why in its flags,
until an *include* decision approves it; a bot's session is flagged `simulated`.
"""

from __future__ import annotations

from perceptlab.server.data.export import iso_utc
from perceptlab.server.design.schema import Design
from perceptlab.server.panels.protocols import listed_params, panel_params
from perceptlab.server.store.models import Experiment, ExperimentVersion, Participant
from perceptlab.server.trust.quality import held_back, too_fast
from sqlalchemy import select
from sqlalchemy.orm import Session

COLUMNS = [
    "participant",
    "panel_id",
    "completion_code",
    "completed_at",
    "session_s",
    "min_session_s",
    "flags",
]


def completion_codes(session: Session, slug: str) -> tuple[list[str], list[dict]]:
    """The columns and rows of the completed sessions of experiment `slug`."""
    if session.scalar(select(Experiment.id).where(Experiment.slug == slug)) is None:
        raise ValueError(f"slug: no experiment '{slug}' in the database")
    query = (
        select(Participant, ExperimentVersion)
        .join(ExperimentVersion, Participant.version_id == ExperimentVersion.id)
        .join(Experiment, ExperimentVersion.experiment_id == Experiment.id)
        .where(
            Experiment.slug == slug,
            Participant.completed_at.is_not(None),
            Participant.pilot.is_(False),
        )
        .order_by(Participant.completed_at, Participant.id)
    )
    designs: dict[int, Design] = {}
    extra: list[str] = []
    rows = []
    held = held_back(session, slug)
    for participant, version in session.execute(query):
        if version.id not in designs:
            designs[version.id] = Design.model_validate(version.design)
        design = designs[version.id]
        id_param = panel_params(design)[0]
        flags = session_flags(participant)
        verdict = held.get(participant.id)
        withheld = verdict is not None and not verdict.approved
        if verdict is not None:
            said = "approved by the experimenter" if verdict.approved else "code held back"
            flags.append(f"{said}: {verdict.reason}")
        row = {
            "participant": participant.id,
            "panel_id": participant.panel.get(id_param, "") if id_param else "",
            "completion_code": "" if withheld else participant.completion_code,
            "completed_at": iso_utc(participant.completed_at),
            "session_s": round((participant.completed_at - participant.started_at).total_seconds()),
            "min_session_s": round(participant.min_seconds or 0),
            "flags": "; ".join(flags),
        }
        for name in listed_params(design):
            if name != id_param:
                row[name] = participant.panel.get(name, "")
                extra += [name] if name not in extra else []
        rows.append(row)
    return [*COLUMNS, *extra], rows


def session_flags(participant: Participant) -> list[str]:
    """A bot's session, one faster than its clips play, one in a browser seen under another id."""
    flags = ["simulated"] if participant.simulated else []
    if too_fast(participant):
        flags.append("faster than its clips play")
    if participant.same_browser_as is not None:
        flags.append(f"same browser as participant {participant.same_browser_as}")
    return flags
