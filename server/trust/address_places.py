"""How many places of a quota one address may hold with participants no panel has verified.

Without a check with the panel (`panels/verification.py`), a panel id of the right format is
all a start needs, so one machine could make up ids and fill a quota: the start limit alone
(`limits.py`) admits about a hundred starts in a minute and a bit. Here a panel study with a
quota gives one client address at most `places_per_address` (a setting, 3 by default) places at
once, counted as the quota counts them (`assignment.py`: completed, or still able to finish); a
place given back (the session went quiet) can be taken again. A few people of one household
still fit; more from one address need it in `rate_limit_exempt`. A link study is not bounded:
it has no panel id to make up, and a lab's computers often share one address. The address
is kept only as a keyed hash (`Participant.address`).
"""

from __future__ import annotations

from datetime import timedelta

from perceptlab.server.design.schema import Design
from perceptlab.server.participation.assignment import last_activity, status
from perceptlab.server.refusal import Refusal
from perceptlab.server.store.models import ExperimentVersion, Participant, utcnow
from sqlalchemy import or_, select
from sqlalchemy.orm import Session


def places_of_address(session: Session, design: Design, experiment_id: int, address: str) -> int:
    """Places of the experiment held by sessions from this address (keyed hash)."""
    now = utcnow()
    cutoff = now - timedelta(minutes=design.assignment.session_timeout_minutes)
    rows = session.execute(
        select(Participant.id, Participant.started_at, Participant.completed_at)
        .join(ExperimentVersion)
        .where(
            ExperimentVersion.experiment_id == experiment_id,
            Participant.address == address,
            Participant.pilot.is_(False),
            or_(Participant.completed_at.is_not(None), Participant.started_at >= cutoff),
        )
    ).all()
    active = last_activity(session, [row.id for row in rows if row.completed_at is None])
    return sum(
        status(design, row.started_at, row.completed_at, active.get(row.id), now) != "dropped"
        for row in rows
    )


def refuse_crowded_address(
    session: Session, design: Design, experiment_id: int, address: str, limit: int
) -> None:
    """Refuse a new unverified place to an address that holds `limit` places of the quota
    (call with the experiment's lock held, so simultaneous starts are counted one by one)."""
    if design.assignment.quota is None:
        return  # no quota to fill: a place taken keeps no one else out
    if design.recruitment == "link":
        # A link has no panel id to make up (a person is a browser), and a lab's computers
        # usually share one address: the bound is for panel ids no panel has checked.
        return
    if places_of_address(session, design, experiment_id, address) >= limit:
        raise Refusal(
            "rate_limited",
            "client",
            f"{limit} sessions of this study are already under way or done from this "
            "address: please take part from your own connection, or try again later",
            retry_after=60,
        )
