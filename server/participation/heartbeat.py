"""The page's heartbeat: while a session's page is open and visible it says so every 20 s
(`web/static/net/heartbeat.js`), so the dashboard can tell who is there now (last seen), also
between answers (a clip playing, a participant reading the instructions).

A beat is one UPDATE of the participant's row; a finished session's beats are ignored.
"""

from __future__ import annotations

from perceptlab.server.store.models import Participant, utcnow
from sqlalchemy import update
from sqlalchemy.orm import Session


def beat(session: Session, participant: Participant) -> None:
    if participant.completed_at is not None:
        return
    session.execute(
        update(Participant).where(Participant.id == participant.id).values(last_seen_at=utcnow())
    )
    session.commit()
