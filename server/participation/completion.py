"""What a session must show before it gets its completion code, besides every trial answered.

- **Plausible timing.** The page opens the rating only once the clip has played to its end, so a
  session that played its clips cannot complete sooner than they take to play once each
  (`Participant.min_seconds`, summed at the start from the clips' MP4 headers; an adaptive
  trial's clips are added as it is answered). The time is the
  server's, from the start to the completion: a browser's clock or an `rt_ms` of 0 sent by a
  script proves nothing, and a response outbox flushed in a burst after a minute offline does
  not shorten it. On a panel design a session faster than `quality.MIN_FRACTION` of that is
  refused its code, which is a claim to payment; no one who watched the clips is ever refused.
  The refusal says so in the same words for every session: a number in it would tell the
  participant something of their cell (its clips' length). On a link design (no payment) it
  completes, and the export, `perceptlab codes` and the dashboard show its time beside the
  minimum. A bot on a panel design is not judged by the clock (`quality.clock_exempt`).
- **Junk sessions** (the design's `quality:` rules, `quality.py`) complete but are held back
  from their code: the reason is stored with the completion (`Participant.held_reason`), and
  such a session takes no place in the quota.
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
from perceptlab.server.store.models import ExperimentVersion, Participant
from perceptlab.server.trust.quality import answers_of, clock_exempt, held_reasons, too_fast
from sqlalchemy import select
from sqlalchemy.orm import Session

log = logging.getLogger("perceptlab")

# One wording for every session of every design: no figure of the session or its cell in it.
TOO_FAST = "this session went faster than its clips can be played, so it cannot be completed yet"


def check_completion(session: Session, participant: Participant, design: Design) -> None:
    """Refuse an implausibly fast panel session, or one past its cell's quota; note why the
    design's rules hold a session's code back (`held_reason`: it then takes no place). The
    quota check leaves the experiment's lock held: the caller marks the completion and
    commits."""
    if design.adaptive is not None:
        running = [track.procedure.name for track in progress(session, participant, design).running]
        if running:
            # The names carry conditions: the server's log has them, the participant does not.
            log.info("completion refused: procedure(s) %s still run", ", ".join(running))
            raise Refusal("conflict", "token", "the session is not finished: trials are still due")
    if (
        design.recruitment != "link"
        and not participant.pilot
        and not clock_exempt(participant, design)
        and too_fast(participant)
    ):
        raise Refusal("conflict", "token", TOO_FAST)
    if design.quality is not None:
        answers = answers_of(session, [participant.id])[participant.id]
        participant.held_reason = ", ".join(held_reasons(participant, design, answers)) or None
    if design.assignment.quota is None or participant.pilot or participant.held_reason:
        return
    experiment_id = session.scalar(
        select(ExperimentVersion.experiment_id).where(
            ExperimentVersion.id == participant.version_id
        )
    )
    session.commit()  # end the read: the check must begin with the lock
    lock_experiment(session, experiment_id)
    check_quota_at_completion(session, participant, design, experiment_id)
