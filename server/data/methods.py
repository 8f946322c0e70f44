"""`perceptlab methods SLUG`: the Method and Results sections of an experiment, written from
its design and its data, for the researcher to edit rather than to write.

In two steps, as the report (`planning/reports.py`): :func:`gathered` reads from the database
what the text says (the sessions, the exclusions, the clips' durations, the preregistration
lock, the responses the analysis keeps); :func:`analysed` runs the declared analysis on them,
with no database, through the very functions the report uses (`reports.analysed`,
`choice_analysis.analysed`). :func:`written` makes the text from those two: every number in the
Results is formatted by the report's own APA functions from the report's own result object, so
no number is typed twice (tests/server/data/test_methods.py parses both and compares them).
"""

from __future__ import annotations

import statistics
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from perceptlab.server.data.methods_format import FORMATS, Block, rendered
from perceptlab.server.store.models import Experiment, ExperimentVersion, Participant
from sqlalchemy import select

if TYPE_CHECKING:
    from perceptlab.server.design.schema import Design
    from perceptlab.server.planning.reports import Declared
    from perceptlab.server.review.exclusions import Screened
    from sqlalchemy.orm import Session

__all__ = ["FORMATS", "Facts", "analysed", "gathered", "methods_text", "written"]


@dataclass
class Facts:
    """What the Method section reports, as read from the database."""

    design: Design
    screened: Screened
    declared: Declared | None  # the report's analysis call and lock (rating designs)
    preregistration: dict[str, Any]  # lock.status
    recruited: int = 0  # sessions started (pilots apart)
    completed: int = 0
    withdrawn: int = 0
    pilots: int = 0
    simulated: int = 0
    median_minutes: float | None = None  # completed sessions of people (not bots)
    timed: int = 0  # the sessions that median is of
    devices: dict[str, int] = field(default_factory=dict)  # device class -> completed sessions
    calibrated: int = 0  # sessions with a screen calibration
    clip_seconds: list[float] = field(default_factory=list)  # main clips, as their files say
    versions: list[int] = field(default_factory=list)  # version numbers with participants


def gathered(session: Session, slug: str, include_pilot: bool = False) -> Facts:
    """Everything the text needs from the database, for the newest version's design."""
    from perceptlab.server.planning import reports
    from perceptlab.server.planning.lock import status
    from perceptlab.server.review.exclusions import screened_data

    screened = screened_data(session, slug, include_pilot=include_pilot)
    design = screened.design
    declared = None
    if design.trial != "choice":
        declared = reports.declared(session, slug, include_pilot, screened=screened)
    prereg = declared.preregistration if declared else status(session, slug)
    facts = Facts(design, screened, declared, prereg)
    experiment = session.scalar(select(Experiment).where(Experiment.slug == slug))
    assert experiment is not None  # screened_data found its design
    people = session.scalars(
        select(Participant)
        .join(ExperimentVersion)
        .where(ExperimentVersion.experiment_id == experiment.id)
    ).all()
    durations = []
    devices: Counter[str] = Counter()
    versions = set()
    for person in people:
        if person.pilot and not include_pilot:
            facts.pilots += 1
            continue
        facts.recruited += 1
        facts.simulated += person.simulated
        facts.withdrawn += person.withdrawn_at is not None
        facts.calibrated += person.calibration is not None
        versions.add(person.version.number)
        if person.completed_at is not None:
            facts.completed += 1
            devices[person.device_class or "unknown"] += 1
            if not person.simulated:  # a bot's time says nothing about people's
                durations.append((person.completed_at - person.started_at).total_seconds())
    if durations:
        facts.median_minutes = round(statistics.median(durations) / 60, 1)
        facts.timed = len(durations)
    facts.devices = dict(devices)
    facts.versions = sorted(versions)
    facts.clip_seconds = _clip_seconds(session, experiment.id, design)
    return facts


def _clip_seconds(session: Session, experiment_id: int, design: Design) -> list[float]:
    """The durations the newest version's main clip files declare (MP4), where present."""
    from perceptlab.server.catalog.clips import mp4_seconds

    folder = session.scalar(
        select(ExperimentVersion.clip_dir)
        .where(ExperimentVersion.experiment_id == experiment_id)
        .order_by(ExperimentVersion.number.desc())
    )
    if not folder:
        return []
    seconds = [mp4_seconds(Path(folder) / stimulus.file) for stimulus in design.stimuli]
    return [s for s in seconds if s is not None]


def analysed(facts: Facts, progress=None) -> dict[str, Any]:
    """The report's result: `reports.analysed` (a rating design) or the choice report's
    tables (`choice_analysis.analysed`, without a figure's bytes mattering). Raises ValueError
    when the data do not allow the analysis yet."""
    if facts.design.trial == "choice":
        from perceptlab.server.planning.choice_analysis import analysed as choice

        if facts.screened.data.empty:
            raise ValueError(f"slug: experiment '{facts.design.slug}' has no responses yet")
        return choice(facts.design, facts.screened.data)
    from perceptlab.server.planning import reports

    if facts.design.analysis is None:  # as the dashboard's report, which has nothing to run
        raise ValueError(
            f"slug: design '{facts.design.slug}' declares no analysis: section to report"
        )
    if facts.screened.data.empty:
        raise ValueError(f"slug: experiment '{facts.design.slug}' has no responses yet")
    assert facts.declared is not None
    return reports.analysed(facts.declared, progress)


def blocks(facts: Facts, result: dict[str, Any]) -> list[Block]:
    """The Method and Results sections as blocks (headings, paragraphs, lists, tables)."""
    from perceptlab.server.data.methods_results import results_section
    from perceptlab.server.data.methods_text import method_section

    return [
        Block("h1", facts.design.title),
        *method_section(facts, result),
        *results_section(facts, result),
    ]


def written(facts: Facts, result: dict[str, Any], fmt: str = "md") -> str:
    """The Method and Results text in ``fmt`` (md, tex or docx-md) from ``result``, the
    report's own result object (:func:`analysed`)."""
    if fmt not in FORMATS:
        raise ValueError(f"--format: one of {', '.join(FORMATS)}, not {fmt!r}")
    return rendered(blocks(facts, result), fmt)


def methods_text(session: Session, slug: str, fmt: str = "md", include_pilot: bool = False) -> str:
    """:func:`written` of :func:`gathered` and :func:`analysed`, in one call."""
    facts = gathered(session, slug, include_pilot)
    return written(facts, analysed(facts), fmt)
