"""The preregistration lock: a design's text, analysis plan and exclusion rules under one hash.

`perceptlab lock SLUG` stores, once per experiment, the newest version's design text (YAML and
stimulus CSV as stored), the analysis the design declares (as the keyword arguments of the
analysis call, `analysis_plan.analysis_call`, so a plan written another way but running the
same analysis is the same plan) and the exclusion rules, with the SHA-256 of their canonical
JSON. Every report then carries :func:`status`: the lock's hash and whether the report was made
from exactly what was locked; when it was not, it says which part differs (the design text, the
analysis, e.g. a flag given on the command line, or the exclusion rules).
"""

from __future__ import annotations

import hashlib
import json
from typing import Any

from perceptlab.server.data.export import iso_utc
from perceptlab.server.design.schema import Design, Exclusions
from perceptlab.server.planning.analysis_plan import analysis_call
from perceptlab.server.store.models import Experiment, ExperimentVersion, Preregistration
from sqlalchemy import select
from sqlalchemy.orm import Session

PARTS = {
    "design_text": "the design text",
    "analysis": "the analysis",
    "exclusions": "the exclusion rules",
}


def frozen(design_text: str, call: dict[str, Any], design: Design) -> dict[str, Any]:
    """What a lock holds: the design text, the analysis call and the exclusion rules."""
    rules = design.analysis.exclusions if design.analysis else Exclusions()
    return {"design_text": design_text, "analysis": call, "exclusions": rules.model_dump()}


def digest(parts: dict[str, Any]) -> str:
    canonical = json.dumps(parts, sort_keys=True, separators=(",", ":"), ensure_ascii=False)
    return hashlib.sha256(canonical.encode("utf-8")).hexdigest()


def _newest(session: Session, slug: str) -> tuple[Experiment, ExperimentVersion]:
    experiment = session.scalar(select(Experiment).where(Experiment.slug == slug))
    if experiment is None:
        raise ValueError(f"slug: no experiment '{slug}' in the database (serve it once first)")
    version = session.scalar(
        select(ExperimentVersion)
        .where(ExperimentVersion.experiment_id == experiment.id)
        .order_by(ExperimentVersion.number.desc())
    )
    return experiment, version


def lock(session: Session, slug: str) -> Preregistration:
    """Lock the newest version's design, analysis and exclusions; refuse to lock twice with a
    different content (the same content again returns the existing lock)."""
    experiment, version = _newest(session, slug)
    design = Design.model_validate(version.design)
    if design.analysis is None:
        raise ValueError(f"slug: design '{slug}' declares no analysis: section to preregister")
    parts = frozen(version.text, analysis_call(design.analysis), design)
    sha = digest(parts)
    existing = session.scalar(
        select(Preregistration).where(Preregistration.experiment_id == experiment.id)
    )
    if existing is not None:
        if existing.sha256 == sha:
            return existing
        raise ValueError(
            f"slug: '{slug}' was locked at {iso_utc(existing.locked_at)} as {existing.sha256}; "
            "a lock is not replaced (the design, analysis or exclusions changed since)"
        )
    entry = Preregistration(
        experiment_id=experiment.id,
        sha256=sha,
        version_number=version.number,
        design_text=version.text,
        plan={"analysis": parts["analysis"], "exclusions": parts["exclusions"]},
    )
    session.add(entry)
    session.commit()
    return entry


def status(session: Session, slug: str, call: dict[str, Any] | None = None) -> dict[str, Any]:
    """The lock as a report shows it, for a report made now with ``call`` (default: the
    newest design's declared analysis): ``{"locked", "sha256", "locked_at", "version",
    "matches", "changed", "message"}``."""
    experiment, version = _newest(session, slug)
    entry = session.scalar(
        select(Preregistration).where(Preregistration.experiment_id == experiment.id)
    )
    if entry is None:
        return {"locked": False, "matches": None, "message": "not preregistered (no lock)"}
    design = Design.model_validate(version.design)
    now = frozen(version.text, call if call is not None else analysis_call(design.analysis), design)
    then = {"design_text": entry.design_text, **entry.plan}
    # through JSON, so that a tuple and a list (or 1 and 1.0 read back) compare as stored
    changed = [PARTS[k] for k in PARTS if _plain(now[k]) != _plain(then[k])]
    locked_at = iso_utc(entry.locked_at)
    if changed:
        message = (
            f"NOT the preregistered plan: {', '.join(changed)} differ(s) from the lock "
            f"{entry.sha256[:12]} of {locked_at} (version {entry.version_number}); this report "
            f"was made with {digest(now)[:12]}"
        )
    else:
        message = f"preregistered: lock {entry.sha256[:12]} of {locked_at}; this report follows it"
    return {
        "locked": True,
        "sha256": entry.sha256,
        "locked_at": locked_at,
        "version": entry.version_number,
        "matches": not changed,
        "changed": changed,
        "message": message,
    }


def _plain(value: Any) -> Any:
    return json.loads(json.dumps(value, sort_keys=True))
