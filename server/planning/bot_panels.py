"""The made-up panel ids a bot (`bots.py`) starts with on a panel design.

Each has the format of the panel's own ids, so the server checks it as it checks a person's;
the bot's start also says `simulated: true`, which a server takes on a panel design only when
it allows simulated participants (`trust/simulated.py`). The study's ids (Prolific's
STUDY_ID, an MTurk-style hitId) are one per run, as every participant of a study shares them;
the participant's own (PROLIFIC_PID and SESSION_ID, workerId and assignmentId, a custom
panel's id and parameters) are new for each bot.
"""

from __future__ import annotations

import random
import string
from typing import Any

# Where an MTurk-style panel's sandbox takes the form the page posts at the end: a bot never
# posts it, but the session stores it as a worker's would.
MTURK_SUBMIT_TO = "https://workersandbox.mturk.com"
_CAPITALS = string.ascii_uppercase + string.digits


def _hex(rng: random.Random, digits: int) -> str:
    return f"{rng.getrandbits(4 * digits):0{digits}x}"


def _capitals(rng: random.Random, length: int) -> str:
    return "".join(rng.choice(_CAPITALS) for _ in range(length))


def study_ids(config: dict[str, Any], rng: random.Random) -> dict[str, str]:
    """The ids every bot of a run shares, from the page config's `recruitment`."""
    if config.get("recruitment") == "prolific":
        return {"STUDY_ID": _hex(rng, 24)}
    if config.get("recruitment") == "mturk":
        return {"hitId": _capitals(rng, 30), "turkSubmitTo": MTURK_SUBMIT_TO}
    return {}


def panel_ids(config: dict[str, Any], shared: dict[str, str], rng: random.Random) -> dict[str, str]:
    """One bot's panel parameters: none on a link design, else the panel's made-up ids."""
    recruitment = config.get("recruitment", "link")
    if recruitment == "prolific":
        return {"PROLIFIC_PID": _hex(rng, 24), "SESSION_ID": _hex(rng, 24), **shared}
    if recruitment == "mturk":
        return {"workerId": "A" + _capitals(rng, 13), "assignmentId": _capitals(rng, 30), **shared}
    if recruitment == "custom":
        return {name: f"sim{_hex(rng, 16)}" for name in config.get("panel_params") or []}
    return {}
