"""What the dashboard's data-quality pictures are drawn from, for the sessions that count
(pilots aside): the main trials' response times against the clips' playing time, each
session's spread of ratings (straight-lining shows as 0), its failed catch trials, and the
quota of each between cell.

One query fetches every answered trial of the experiment; the figures are made in one pass
over it, so the cost does not grow with a query per participant.
"""

from __future__ import annotations

import statistics

from perceptlab.server.catalog.registry import Served
from perceptlab.server.design.schedule import between_cells
from perceptlab.server.design.schema import Design
from perceptlab.server.review.exclusions import catch_answers
from perceptlab.server.store.models import ExperimentVersion, Participant, Response, Trial
from sqlalchemy import select
from sqlalchemy.orm import Session

RT_BIN_MS = 250  # response-time histogram bins
RT_MAX_MS = 5000  # slower answers share the last bin


def quality(session: Session, served: Served, experiment_id: int) -> dict:
    """`{"rt", "clip_ms", "spread", "catch", "cells", "target"}` for experiment `experiment_id`."""
    design = served.design
    answers = catch_answers(session, design.slug)
    query = (
        select(
            Response.participant_id,
            Response.value,
            Response.rt_ms,
            Trial.stimulus,
            Trial.practice,
            Trial.catch,
            ExperimentVersion.number,
        )
        .join(Trial, Response.trial_id == Trial.id)
        .join(Participant, Response.participant_id == Participant.id)
        .join(ExperimentVersion, Participant.version_id == ExperimentVersion.id)
        .where(ExperimentVersion.experiment_id == experiment_id, Participant.pilot.is_(False))
    )
    counts = [0] * (RT_MAX_MS // RT_BIN_MS + 1)
    ratings: dict[int, list[float]] = {}
    failed: dict[int, int] = {}
    for participant, value, rt_ms, stimulus, practice, catch, version in session.execute(query):
        if catch:
            expected = answers.get((version, stimulus))
            missed = expected is not None and abs(value - expected.answer) > expected.tolerance
            failed[participant] = failed.get(participant, 0) + int(missed)
        elif not practice:
            counts[min(int(rt_ms // RT_BIN_MS), len(counts) - 1)] += 1
            ratings.setdefault(participant, []).append(value)
    files = [stimulus.file for stimulus in design.every_stimulus]
    lengths = [s for s in (served.clips.seconds(file) for file in files) if s is not None]
    return {
        "rt": {"bin_ms": RT_BIN_MS, "max_ms": RT_MAX_MS, "counts": counts},
        "clip_ms": round(statistics.median(lengths) * 1000) if lengths else None,
        # population SD of each session's main ratings (of two or more, as the zero_variance
        # rule judges them): 0 is the same answer every time
        "spread": {
            str(p): round(statistics.pstdev(v), 3) for p, v in ratings.items() if len(v) > 1
        },
        "catch": {
            "trials": len(design.catch_trials),
            "failed": {str(p): n for p, n in failed.items()},
        },
        "cells": [
            {"between": cell, "quota": design.assignment.quota} for cell in between_cells(design)
        ],
        "target": wanted(design),
    }


def wanted(design: Design) -> int | None:
    """How many completions the study wants: its quota in every cell, else the design's
    `target_participants` if it names one (None: it wants no number, and none is drawn)."""
    cells = len(between_cells(design))
    if design.assignment.quota is not None:
        return design.assignment.quota * cells
    if "target_participants" in design.model_fields_set:
        return design.target_participants
    return None
