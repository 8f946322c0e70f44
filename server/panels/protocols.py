"""Crowdsourcing panels: which URL parameters identify a participant, and how a session ends.

- prolific: PROLIFIC_PID, STUDY_ID, SESSION_ID; completion by redirect to Prolific with the code.
- mturk: the ExternalQuestion protocol (workerId, assignmentId, hitId, turkSubmitTo); the page
  runs in an iframe, `assignmentId=ASSIGNMENT_ID_NOT_AVAILABLE` is a preview, completion is a
  form POST to `{turkSubmitTo}/mturk/externalSubmit` carrying assignmentId.
- custom: parameter names and a completion URL template from the design.
- link: no panel; the browser keeps a random id.
"""

from __future__ import annotations

from urllib.parse import quote, urlsplit
from xml.sax.saxutils import escape

from perceptlab.server.design.schema import Design

PROLIFIC_COMPLETE = "https://app.prolific.com/submissions/complete?cc={code}"
PARAMS = {
    "prolific": ("PROLIFIC_PID", ["PROLIFIC_PID", "STUDY_ID", "SESSION_ID"]),
    "mturk": ("workerId", ["workerId", "assignmentId", "hitId", "turkSubmitTo"]),
    "link": (None, []),
}
# In the MTurk-style protocol, this assignmentId means the task is previewed, not accepted yet:
# the page then describes the study and starts nothing, and a start is refused.
MTURK_PREVIEW = "ASSIGNMENT_ID_NOT_AVAILABLE"
NAMES = {"prolific": "Prolific", "mturk": "MTurk", "custom": "your panel", "link": ""}
# How a participant gives a place back on each panel, when the study cannot take them.
RETURN = {
    "prolific": "please return your submission on Prolific",
    "mturk": "please return the HIT on MTurk",
    "custom": "please go back to the panel you came from",
}
# Panel parameters that are not about the participant (exported and listed: the others).
NOT_LISTED = {"turkSubmitTo"}


def panel_params(design: Design) -> tuple[str | None, list[str]]:
    """The URL parameter holding the participant id, and every parameter to keep."""
    if design.recruitment == "custom":
        panel = design.custom_panel
        return panel.id_param, [panel.id_param, *panel.params]
    return PARAMS[design.recruitment]


def panel_name(design: Design) -> str:
    return NAMES[design.recruitment]


def listed_params(design: Design) -> list[str]:
    """The panel parameters about the participant, exported and listed with the codes."""
    return [name for name in panel_params(design)[1] if name not in NOT_LISTED]


def full_message(design: Design, *, late: bool = False) -> str:
    """What a participant the study cannot take is told: the panel's way to give it back."""
    text = (
        "the study filled up while you took part, so this session cannot be completed"
        if late
        else "this study is full"
    )
    way = RETURN.get(design.recruitment)
    return f"{text}: {way} so that the place goes to someone else" if way else f"{text}: thank you"


def no_consent_url(design: Design) -> str | None:
    """Where someone who declines consent goes: Prolific's completion URL with the design's
    no-consent code, so their submission is marked as such (None: the page says what to do)."""
    if design.recruitment != "prolific" or not design.no_consent_code:
        return None
    return PROLIFIC_COMPLETE.format(code=quote(design.no_consent_code))


def completion(
    design: Design, code: str, panel: dict[str, str], participant: str, *, pilot: bool = False
) -> dict:
    """Where the page sends the participant once done: a redirect, a form POST, or nothing
    (a pilot session stays on the page, which shows its code)."""
    if pilot:
        return {}
    if design.recruitment == "prolific":
        return {"redirect_url": PROLIFIC_COMPLETE.format(code=quote(code))}
    if design.recruitment == "mturk":
        base = panel.get("turkSubmitTo", "")
        if urlsplit(base).scheme not in ("http", "https"):
            return {}
        fields = {"assignmentId": panel.get("assignmentId", ""), "completion_code": code}
        return {"submit_url": base.rstrip("/") + "/mturk/externalSubmit", "submit_fields": fields}
    if design.recruitment == "custom":
        values = {key: quote(value, safe="") for key, value in panel.items()}
        member = panel.get(design.custom_panel.id_param, participant)  # the id, not custom:id
        values.update(code=quote(code, safe=""), participant=quote(member, safe=""))
        template = design.custom_panel.completion_url
        try:
            return {"redirect_url": template.format(**values)}
        except (KeyError, IndexError, ValueError):
            return {}  # a parameter the template names did not come: show the code instead
    return {}


def external_question(url: str, frame_height: int = 800) -> str:
    """The MTurk-style ExternalQuestion XML that embeds the experiment at `url`."""
    schema = (
        "http://mechanicalturk.amazonaws.com/AWSMechanicalTurkDataSchemas/"
        "2006-07-14/ExternalQuestion.xsd"
    )
    return (
        f'<?xml version="1.0" encoding="UTF-8"?>\n<ExternalQuestion xmlns="{schema}">\n'
        f"  <ExternalURL>{escape(url)}</ExternalURL>\n"
        f"  <FrameHeight>{frame_height}</FrameHeight>\n</ExternalQuestion>\n"
    )
