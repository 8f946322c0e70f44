"""What keeps a newcomer from starting a session now, said on the study's first page before its
consent (a start would be refused anyway, only after "I agree"): the study is paused or closed
(`recruiting.py`), or a panel study's link lacks the panel's participant id (`identity.py`).

The server says what is wrong (the page's config, `PageConfig.entry`); the page says it in the
study's language from its catalog (`entry.PROBLEM`), unless it resumes a session this browser
already has: a session started may always finish.
"""

from __future__ import annotations

from typing import Literal

from perceptlab.server.catalog.registry import Served
from perceptlab.server.design.schema import Design
from perceptlab.server.panels.protocols import panel_name, panel_params
from perceptlab.server.participation.recruiting import State, recruiting_state
from pydantic import BaseModel, Field
from sqlalchemy import Connection
from sqlalchemy.orm import Session


class Entry(BaseModel):
    """Why a newcomer cannot start now."""

    problem: Literal["paused", "closed", "no_panel_id"]
    panel: str | None = Field(None, description="no_panel_id: the panel to open the study from")
    param: str | None = Field(None, description="no_panel_id: the URL parameter it lacks")


def recruiting_of(connection: Connection | Session, served: Served) -> State:
    """Whether the served study takes new participants (its experiment's row; one statement,
    on an autocommit connection no BEGIN or ROLLBACK around it)."""
    return recruiting_state(connection, served.experiment_id)


def entry_problem(design: Design, recruiting: State, query: dict[str, str]) -> Entry | None:
    """What a start from a page with this URL query would be refused for, before any consent,
    as `participants.start_or_resume` refuses it: a pilot (`?pilot`) may start while the
    study is paused and needs no panel id; nobody starts once it is closed."""
    pilot = "pilot" in query
    if recruiting == "closed" or (recruiting == "paused" and not pilot):
        return Entry(problem=recruiting)
    id_param, _ = panel_params(design)
    if id_param and not pilot and not query.get(id_param):
        return Entry(problem="no_panel_id", panel=panel_name(design), param=id_param)
    return None
