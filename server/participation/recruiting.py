"""Whether an experiment takes new participants: open, paused or closed.

The state is a column of the experiment's row, so every worker and every instance on the
database sees a change (no restart, no message between processes): every start at once, a
study's page within a second (`recruiting_seen.py`). Paused and closed
both turn away *new* sessions with a refusal that says so; a session already started may
always finish (its answers, events and completion are not affected). Pilot sessions may
still start while a study is paused (to try a change before resuming), not once it is closed.
"""

from __future__ import annotations

from typing import Literal

from perceptlab.server.refusal import Refusal
from perceptlab.server.store.models import Experiment
from sqlalchemy import Connection, bindparam, select, update
from sqlalchemy.orm import Session

State = Literal["open", "paused", "closed"]
STATES: tuple[State, ...] = ("open", "paused", "closed")
# The CLI's and the dashboard's verbs, and the state each leads to.
ACTIONS: dict[str, State] = {"resume": "open", "pause": "paused", "close": "closed"}
REFUSALS = {
    "paused": "this study is paused and takes no new participants just now: please try again later",
    "closed": "this study is closed and takes no more participants: thank you for your interest",
}


# Built once, of the table (not the ORM class): every page load runs it.
_EXPERIMENTS = Experiment.__table__
_STATE = select(_EXPERIMENTS.c.recruiting).where(_EXPERIMENTS.c.id == bindparam("id"))


def recruiting_state(connection: Connection | Session, experiment_id: int) -> State:
    return connection.scalar(_STATE, {"id": experiment_id})


def refuse_closed(state: State, *, pilot: bool = False) -> None:
    """Refuse a new session of an experiment that is paused (unless a pilot) or closed."""
    if state == "open" or (state == "paused" and pilot):
        return
    raise Refusal("closed", "slug", REFUSALS[state])


def set_recruiting(session: Session, slug: str, action: str) -> State:
    """Apply `pause`, `resume` or `close` to the experiment `slug`; the new state."""
    if action not in ACTIONS:
        raise ValueError(f"action: '{action}' is not one of {', '.join(ACTIONS)}")
    state = ACTIONS[action]
    done = session.execute(
        update(Experiment).where(Experiment.slug == slug).values(recruiting=state)
    )
    if done.rowcount == 0:
        raise ValueError(f"slug: no experiment '{slug}' in the database")
    return state
