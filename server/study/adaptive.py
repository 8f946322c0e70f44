"""Running a participant's adaptive procedures: the next choice trial from the answers so far.

The procedures' state is never stored: it is rebuilt from the participant's stored answers each
time (the procedures in `perceptlab.analysis` are deterministic), so a resumed session, another
server instance and the export all see the same procedure.
"""

from __future__ import annotations

from perceptlab.server.design.schema import Design
from perceptlab.server.store.models import Participant
from sqlalchemy.orm import Session


def start_procedures(
    session: Session, participant: Participant, design: Design, index: int
) -> None:
    """Create the first adaptive trial of a new participant at `index` (after the scheduled
    trials); nothing for a design without `adaptive`."""
    if design.adaptive is None:
        return
    raise NotImplementedError("adaptive procedures are not served yet")
