"""Simulated participants (`perceptlab simulate`) on panel designs: only where the server says so.

A bot on a panel design sends made-up ids of the panel's format and `simulated: true`. Nobody
can tell such a start from a person's by its ids, and a bot is not judged by the clock
(`quality.clock_exempt`), so a server takes them only with `PERCEPTLAB_ALLOW_SIMULATED=true`
(a test, pilot or load-test server, never a live study); otherwise the start is refused and
nothing is stored. Admitted bots count like people: in the cells' balance and in the quota, so
that a power pilot or a load test runs the design as it is. On a link design, where anyone may
start anyway, `simulated` only marks the session (left out of the dashboard's timing).
"""

from __future__ import annotations

from perceptlab.server.design.schema import Design
from perceptlab.server.refusal import Refusal
from perceptlab.server.schemas import ParticipantCreate

REFUSED = (
    "this server takes no simulated participants on a panel design: start it with "
    "PERCEPTLAB_ALLOW_SIMULATED=true (a test or pilot server, never a live study)"
)


def admit_simulated(design: Design, visit: ParticipantCreate, allowed: bool) -> None:
    """Refuse a simulated start on a panel design unless the server allows simulated ones."""
    if visit.simulated and design.recruitment != "link" and not allowed:
        raise Refusal("excluded", "simulated", REFUSED)
