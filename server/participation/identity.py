"""Who is taking part: an identity derived on the server, and the secret that resumes a session.

- On a panel design (prolific, mturk, custom) the participant is the panel's id, prefixed by the
  panel: ``prolific:<PROLIFIC_PID>``. The `client_id` the browser sends is then only the
  browser's own id; a second panel id from one browser is flagged (`same_browser_as`). A start
  without the panel's id is refused, unless it is a *pilot*: a try-out that never counts in
  quotas or cell balance (``pilot: true``, the page's ``?pilot`` parameter).
- A panel id must have its panel's format (`FORMATS`) and is stored in the panel's case
  (`CASE`): a Prolific id is 24 hex digits, kept in lower case.
- On a link design the participant is the browser's random id.
- A session is resumed through a new start only by the browser that holds its resume secret
  (sent by the page with every start; the server keeps its SHA-256). A known id without it is
  refused: knowing someone's panel id gives neither their token, nor their progress, nor their
  completion code.
"""

from __future__ import annotations

import hashlib
import hmac
import re
import secrets
from dataclasses import dataclass

from perceptlab.server.design.schema import Design
from perceptlab.server.panels.protocols import MTURK_PREVIEW, panel_name, panel_params
from perceptlab.server.refusal import Refusal
from perceptlab.server.schemas import ParticipantCreate
from perceptlab.server.store.models import Participant

# What a panel id may look like, after `CASE` (an unfilled placeholder such as {{%PROLIFIC_PID%}}
# is none of them). Prolific's ids are 24 hex digits; MTurk's worker ids are its API's
# CustomerId, `^A[A-Z0-9]+$` of at most 64 characters; a custom panel's, letters, digits and
# _ . @ + -.
PANEL_ID = re.compile(r"[A-Za-z0-9_.@+-]{1,100}")
FORMATS = {
    "prolific": (re.compile(r"[0-9a-f]{24}"), "24 hexadecimal digits"),
    "mturk": (re.compile(r"A[A-Z0-9]{1,63}"), "an A and up to 63 capital letters and digits"),
    "custom": (PANEL_ID, "up to 100 letters, digits and _ . @ + -"),
}
# Panels whose ids do not depend on case: an id is stored in this case, so a copy of a real id in
# the other case is the same person, not a second one.
CASE = {"prolific": str.lower, "mturk": str.upper}


@dataclass(frozen=True)
class Identity:
    client_id: str  # who takes part, as stored: `prolific:<PID>`, a browser's id, `pilot:<id>`
    browser_id: str  # the id the browser keeps
    pilot: bool = False
    panel_id: str | None = None  # the panel's id, in the panel's case (None: no panel)


def identify(design: Design, visit: ParticipantCreate) -> Identity:
    """The identity of a start request, or a refusal saying what the link is missing."""
    if visit.pilot:
        return Identity(f"pilot:{visit.client_id}", visit.client_id, pilot=True)
    if design.recruitment == "link":
        return Identity(visit.client_id, visit.client_id)
    id_param, _ = panel_params(design)
    panel_id = visit.panel.get(id_param)
    where = f"panel.{id_param}"
    if not panel_id:
        raise Refusal(
            "excluded",
            where,
            f"this study is taken through {panel_name(design)}: please open it from there "
            f"(its link carries your {id_param})",
        )
    member = panel_member(design, panel_id)
    if member is None:
        _, described = FORMATS[design.recruitment]
        raise Refusal(
            "invalid",
            where,
            f"{id_param} is not a valid {panel_name(design)} id ({described}): check the "
            "study's link",
        )
    if design.recruitment == "mturk" and visit.panel.get("assignmentId") == MTURK_PREVIEW:
        raise Refusal("excluded", "panel.assignmentId", "accept the task first to start the study")
    return Identity(f"{design.recruitment}:{member}", visit.client_id, panel_id=member)


def panel_member(design: Design, panel_id: str) -> str | None:
    """The panel's id as stored (in the panel's case), or None if it is not one of its ids."""
    if len(panel_id) > 100:
        return None
    member = CASE.get(design.recruitment, str)(panel_id)
    pattern, _ = FORMATS[design.recruitment]
    return member if pattern.fullmatch(member) else None


def new_secret() -> str:
    return secrets.token_urlsafe(32)


def secret_hash(secret: str) -> str:
    return hashlib.sha256(secret.encode()).hexdigest()


def check_resume(participant: Participant, secret: str | None, design: Design) -> Participant:
    """`participant` if `secret` is the one its browser holds; otherwise a clear refusal."""
    stored = participant.resume_hash
    if secret and stored and hmac.compare_digest(secret_hash(secret), stored):
        return participant
    if design.recruitment == "link" or participant.pilot:
        whose = "this browser id"
    else:
        whose = f"this {panel_params(design)[0]}"
    raise Refusal(
        "excluded",
        "resume_secret",
        f"{whose} already has a session, started in another browser: please continue it in the "
        "browser where you started (each person takes this study once)",
    )
