"""Who is taking part: an identity derived on the server, and the secret that resumes a session.

- On a panel design (prolific, mturk, custom) the participant is the panel's id, prefixed by the
  panel: ``prolific:<PROLIFIC_PID>``. The `client_id` the browser sends is then only the
  browser's own id; a second panel id from one browser is flagged (`same_browser_as`). A start
  without the panel's id is refused, unless it is a *pilot*: a try-out that never counts in
  quotas or cell balance (``pilot: true``, the page's ``?pilot`` parameter).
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

# What a panel id may look like: letters, digits and _ . @ + - (a Prolific id is 24 hex digits,
# an MTurk worker id upper-case letters and digits). An unfilled placeholder such as
# {{%PROLIFIC_PID%}} is not one.
PANEL_ID = re.compile(r"[A-Za-z0-9_.@+-]{1,100}")


@dataclass(frozen=True)
class Identity:
    client_id: str  # who takes part, as stored: `prolific:<PID>`, a browser's id, `pilot:<id>`
    browser_id: str  # the id the browser keeps
    pilot: bool = False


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
    if PANEL_ID.fullmatch(panel_id) is None:
        raise Refusal(
            "invalid", where, f"{id_param} is not a valid participant id: check the study's link"
        )
    if design.recruitment == "mturk" and visit.panel.get("assignmentId") == MTURK_PREVIEW:
        raise Refusal("excluded", "panel.assignmentId", "accept the task first to start the study")
    return Identity(f"{design.recruitment}:{panel_id}", visit.client_id)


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
