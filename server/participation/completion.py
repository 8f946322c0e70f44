"""What a session must show before it gets its completion code, besides every trial answered.

- **Plausible timing.** The page opens the rating only once the clip has played to its end, so a
  session that played its clips cannot complete sooner than they take to play once each
  (`Participant.min_seconds`, summed at the start from the clips' MP4 headers; an adaptive
  trial's clips are added as it is answered). The time is the
  server's, from the start to the completion: a browser's clock or an `rt_ms` of 0 sent by a
  script proves nothing, and a response outbox flushed in a burst after a minute offline does
  not shorten it. On a panel design a session faster than :data:`MIN_FRACTION` of that is
  refused its code, which is a claim to payment; no one who watched the clips is ever refused.
  On a link design (no payment; e.g. `perceptlab simulate`) it completes, and the export,
  `perceptlab codes` and the dashboard show its time beside the minimum.
- **Adaptive procedures finish**: an adaptive session completes only once every procedure has
  stopped (no next trial is due) and every trial created is answered.
- **The quota caps completions**: a session whose cell already has its quota of completed
  sessions is told the panel's way to give the place back (`assignment.py`).
"""

from __future__ import annotations

import logging

from perceptlab.server.design.schema import Design
from perceptlab.server.participation.adaptive import progress
from perceptlab.server.participation.assignment import check_quota_at_completion, lock_experiment
from perceptlab.server.refusal import Refusal
from perceptlab.server.store.models import ExperimentVersion, Participant, utcnow
from sqlalchemy import select
from sqlalchemy.orm import Session

log = logging.getLogger("perceptlab")

# Below this share of the clips' playing time a session was not played through; the margin
# covers the clock's granularity and frames dropped at the end of a clip.
MIN_FRACTION = 0.9


def too_fast(participant: Participant) -> bool:
    """Whether the completed (or, if not, the running) session is shorter than its clips."""
    if not participant.min_seconds:
        return False
    end = participant.completed_at or utcnow()
    return (end - participant.started_at).total_seconds() < MIN_FRACTION * participant.min_seconds


def check_completion(session: Session, participant: Participant, design: Design) -> None:
    """Refuse an implausibly fast panel session, or one past its cell's quota. The quota check
    leaves the experiment's lock held: the caller marks the completion and commits."""
    if design.adaptive is not None:
        running = [track.procedure.name for track in progress(session, participant, design).running]
        if running:
            # The names carry conditions: the server's log has them, the participant does not.
            log.info("completion refused: procedure(s) %s still run", ", ".join(running))
            raise Refusal("conflict", "token", "the session is not finished: trials are still due")
    if design.recruitment != "link" and not participant.pilot and too_fast(participant):
        elapsed = (utcnow() - participant.started_at).total_seconds()
        raise Refusal(
            "conflict",
            "token",
            f"this session ran {elapsed:.0f} s, less than its clips take to play "
            f"({participant.min_seconds:.0f} s): it cannot be completed",
        )
    if design.assignment.quota is None or participant.pilot:
        return
    experiment_id = session.scalar(
        select(ExperimentVersion.experiment_id).where(
            ExperimentVersion.id == participant.version_id
        )
    )
    session.commit()  # end the read: the check must begin with the lock
    lock_experiment(session, experiment_id)
    check_quota_at_completion(session, participant, design, experiment_id)
