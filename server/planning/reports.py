"""The report of an experiment's declared analysis, assembled once for the dashboard
(`GET /admin/e/{slug}/report`) and for `perceptlab analyze SLUG`.

In two steps, so that a caller holds the database only for the first: :func:`declared` reads
what the report is made of (the responses the exclusion rules and the experimenter's decisions
keep, the analysis call of the design's `analysis:` section and of any flags given on top, the
preregistration lock's status for that call); :func:`analysed` computes it, with no database.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from perceptlab.server.planning.analysis_plan import analysis_call, in_design_order
from perceptlab.server.planning.lock import status

if TYPE_CHECKING:
    from collections.abc import Callable

    from perceptlab.server.design.schema import Design
    from perceptlab.server.review.exclusions import Screened
    from sqlalchemy.orm import Session


@dataclass(frozen=True)
class Declared:
    design: Design
    screened: Screened
    call: dict[str, Any]  # the keyword arguments of analyze()
    preregistration: dict[str, Any]  # lock.status of the call


def declared(
    session: Session,
    slug: str,
    include_pilot: bool = False,
    design: Design | None = None,
    given: dict[str, Any] | None = None,
    screened: Screened | None = None,
) -> Declared:
    """What the report of `slug` is made of: `design`'s analysis (default: the screened data's,
    the newest version's), with the options `given` on top; `screened` if already read."""
    if screened is None:
        from perceptlab.server.review.exclusions import screened_data

        screened = screened_data(session, slug, include_pilot=include_pilot)
    design = design or screened.design
    call = analysis_call(design.analysis, given)
    return Declared(design, screened, call, status(session, slug, call))


def analysed(report: Declared, progress: Callable[[str], None] | None = None) -> dict:
    """The result of `analyze()` on the kept responses, in the design's level order, with the
    excluded participants and the lock's status in it. Raises ValueError when the data do not
    allow the analysis (the message says why)."""
    from perceptlab.analysis.report.result import analyze

    result = analyze(
        analysed_frame(report),
        **report.call,
        exclusions_report=report.screened.excluded,
        progress=progress,
    )
    result["meta"]["preregistration"] = report.preregistration
    return result


def analysed_frame(report: Declared):
    """The kept responses, their factors' levels in the design's order."""
    return in_design_order(report.design, report.screened.data)


def scale_range(design: Design, dv: str) -> tuple[int, int] | None:
    """The ends of the scale `dv` is rated on (the first scale's for `response`), for the
    figures' axis; None for anything else (e.g. `rt_ms`)."""
    if design.trial == "choice":
        return None
    named = {scale.name: scale for scale in design.scales or []}
    if dv == "response":
        return design.first_scale.bounds
    return named[dv].bounds if dv in named else None


def html(
    report: Declared,
    stylesheet: str | None = None,
    progress: Callable[[str], None] | None = None,
    title: str | None = None,
    axis: tuple[float, float] | None = None,
) -> str:
    """The report as an HTML page titled `title` (default: the design's title), its figures
    on `axis` (default: the scale's range) with each participant's means; `stylesheet`: the
    URL of report.css, for a page served under a CSP without inline styles (see `to_html`)."""
    from perceptlab.analysis.report.html import to_html

    return to_html(
        analysed(report, progress),
        data=analysed_frame(report),
        title=title or report.design.title,
        stylesheet=stylesheet,
        scale_range=axis or scale_range(report.design, report.call.get("dv", "response")),
    )
