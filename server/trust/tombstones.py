"""Tombstones: an identity that withdrew from an experiment, or whose rows were erased from it,
cannot start it again.

Under `withdrawal: delete` (and after `perceptlab delete`) nothing of the person is left to
recognise them by, so without this the same panel id could start again at once and take a
second place (and a second payment). What is kept is a keyed hash (HMAC with the installation's
secret, `installation.py`) of the experiment's slug and the identity as stored
(`prolific:<PID>`, a browser's id), the reason and the time: nothing personal, and it cannot be
reversed or matched to an id without the secret. A pilot leaves none: a try-out may be run again.
"""

from __future__ import annotations

from perceptlab.server.participation.installation import installation_secret, keyed_hash
from perceptlab.server.store.models import Participant, Tombstone
from sqlalchemy.orm import Session

REFUSAL = (
    "you withdrew from this study (or asked for your data to be erased), so you cannot take it "
    "again"
)


def tombstone_key(session: Session, slug: str, client_id: str) -> str:
    return keyed_hash(installation_secret(session), "tombstone", slug, client_id, length=64)


def bury(session: Session, slug: str, participant: Participant, reason: str) -> None:
    """Keep the tombstone of an erased participant (the caller commits)."""
    if participant.pilot:
        return
    key = tombstone_key(session, slug, participant.client_id)
    if session.get(Tombstone, key) is None:
        session.add(Tombstone(key=key, experiment=slug, reason=reason))
