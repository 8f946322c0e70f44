"""A replication bundle (`perceptlab bundle SLUG -o DIR` or `-o FILE.zip`; the dashboard's
download): everything a journal's data editor asks for, in one folder.

The folder is the experiment's Psych-DS dataset (`psychds.py`: `dataset_description.json`,
`data/`) with, beside it, the text of every design version, the clip manifest (each clip's
content hash, and the clips themselves with ``with_clips``), the preregistration lock and
whether the analysis follows it, the excluded participants with the reasons, the report (HTML),
perceptlab's numbers (`analysis/numbers.tsv`), and `analysis/analysis.R`, which recomputes
them in R from the bundle's files (`bundle_r.py`). README.md says what each file is.

In two steps, as the report is made (`planning/reports.py`), so that a caller holds the database
only for the first: :func:`collect` reads; :func:`files`, :func:`write_bundle` and
:func:`bundle_zip_bytes` compute the analysis and write, with no database.

Nothing in the bundle identifies a participant beyond the export: participants are numbers,
and the panel's ids (`client_id` and the recruitment's URL parameters) are left out unless
``with_panel_ids``.
"""

from __future__ import annotations

import csv
import io
import json
import zipfile
from dataclasses import dataclass, field, replace
from datetime import datetime
from pathlib import Path
from typing import TYPE_CHECKING, Any

from perceptlab.server.data.export_tables import Table
from perceptlab.server.data.psychds import description, file_name, tables
from perceptlab.server.data.spreadsheet import to_csv

if TYPE_CHECKING:
    from perceptlab.server.design.schema import Design
    from perceptlab.server.planning.reports import Declared
    from perceptlab.server.review.exclusions import Screened
    from sqlalchemy.orm import Session

File = bytes | Path  # a file's bytes, or a file on disk to copy (a clip)


@dataclass(frozen=True)
class Version:
    number: int
    created_at: datetime
    text: str
    design: Design
    clip_pins: dict[str, str] | None


@dataclass
class Bundle:
    """What :func:`collect` read: enough to write the bundle without the database."""

    slug: str
    design: Design  # the newest version's
    versions: list[Version]
    parts: list[Table]  # the Psych-DS tables, without the panel's ids unless asked
    screened: Screened
    declared: Declared | None  # a rating design's report (None for a choice design)
    preregistration: dict[str, Any]  # planning.lock.status of the report's analysis
    lock: dict[str, Any] | None  # the stored lock, if any
    clips: list[tuple[str, Path]] = field(default_factory=list)  # (published name, file)
    missing_clips: list[str] = field(default_factory=list)
    with_panel_ids: bool = False


def collect(
    session: Session,
    slug: str,
    *,
    include_pilot: bool = False,
    with_panel_ids: bool = False,
    with_clips: bool = False,
) -> Bundle:
    """Read everything the bundle of `slug` holds (pilot participants only with `include_pilot`;
    the clips' files, found by their pinned content, only with `with_clips`). Raises
    ValueError for an experiment not in the database."""
    from perceptlab.server.design.schema import Design
    from perceptlab.server.planning import reports
    from perceptlab.server.planning.lock import status
    from perceptlab.server.review.exclusions import screened_data
    from perceptlab.server.store.models import Experiment, ExperimentVersion, Preregistration
    from sqlalchemy import select

    screened = screened_data(session, slug, include_pilot=include_pilot)
    design = screened.design
    stored = session.scalars(
        select(ExperimentVersion)
        .join(Experiment)
        .where(Experiment.slug == slug)
        .order_by(ExperimentVersion.number)
    ).all()
    versions = [
        Version(v.number, v.created_at, v.text, Design.model_validate(v.design), v.clip_pins)
        for v in stored
    ]
    parts = tables(session, slug, include_pilot)
    if not with_panel_ids:
        hidden = panel_columns([version.design for version in versions])
        parts = [without(table, hidden) for table in parts]
    if design.trial == "choice":
        declared, preregistration = None, status(session, slug)
    else:
        declared = reports.declared(session, slug, include_pilot, screened=screened)
        preregistration = declared.preregistration
    entry = session.scalar(select(Preregistration).join(Experiment).where(Experiment.slug == slug))
    lock = None
    if entry is not None:
        from perceptlab.server.data.export import iso_utc

        lock = {
            "sha256": entry.sha256,
            "version": entry.version_number,
            "locked_at": iso_utc(entry.locked_at),
            "plan": entry.plan,
            "design_text": entry.design_text,
        }
    bundle = Bundle(slug, design, versions, parts, screened, declared, preregistration, lock)
    bundle.with_panel_ids = with_panel_ids
    if with_clips:
        bundle.clips, bundle.missing_clips = _clip_files(session, slug, stored[-1])
    return bundle


def panel_columns(designs: list[Design]) -> set[str]:
    """The columns that hold a panel's ids: `client_id` and every version's URL parameters."""
    from perceptlab.server.panels.protocols import listed_params

    return {"client_id", *(name for design in designs for name in listed_params(design))}


def without(table: Table, hidden: set[str]) -> Table:
    """The table without the columns `hidden`."""
    columns = {name: doc for name, doc in table.columns.items() if name not in hidden}
    rows = [{name: row.get(name) for name in columns} for row in table.rows]
    return replace(table, columns=columns, rows=rows)


def _clip_files(session: Session, slug: str, newest) -> tuple[list[tuple[str, Path]], list[str]]:
    from perceptlab.server.catalog.clips import ClipLibrary
    from perceptlab.server.catalog.pins import pinned_clips

    if newest.clip_dir is None:
        return [], []
    found, gone = pinned_clips(session, slug, ClipLibrary(Path(newest.clip_dir)))
    return sorted((clip.name, clip.path) for clip in found), gone


def _csv(header: list[str], rows: list[list[Any]]) -> bytes:
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow(header)
    writer.writerows(rows)
    return out.getvalue().encode("utf-8")


def _json(value: Any) -> bytes:
    return (json.dumps(value, indent=1, ensure_ascii=False, default=str) + "\n").encode("utf-8")


def clip_manifest(bundle: Bundle) -> bytes:
    """`materials/clips.csv`: per version, each clip it pinned: its stimulus ids, design file,
    the first 32 hex digits of its SHA-256 and the name it was published under."""
    included = {name for name, _ in bundle.clips}
    rows = []
    for version in bundle.versions:
        ids: dict[str, list[str]] = {}
        for stimulus in version.design.every_stimulus:
            ids.setdefault(stimulus.file, []).append(stimulus.id)
        for file, digest in sorted((version.clip_pins or {}).items()):
            name = digest + Path(file).suffix.lower()
            rows.append(
                [version.number, " ".join(ids.get(file, [])), file, digest, name]
                + ([str(name in included).lower()] if bundle.clips else [])
            )
    header = ["version", "stimuli", "file", "sha256_128", "published_name"]
    return _csv(header + (["in_bundle"] if bundle.clips else []), rows)


def _analysis(bundle: Bundle) -> tuple[dict[str, File], dict[str, float | None] | None, str]:
    """The report, perceptlab's results and numbers, and analysis.R; or, when the data do not
    allow the analysis yet, a note saying why (the third item: README's line about it)."""
    from perceptlab.server.data import bundle_numbers, bundle_r
    from perceptlab.server.data.bundle_r_exclusions import exclusion_settings

    responses = f"data/{file_name(bundle.slug, 'responses')}"
    people = f"data/{file_name(bundle.slug, 'participants')}"
    checks = exclusion_settings(people, [(v.number, v.design) for v in bundle.versions])
    out: dict[str, File] = {}
    try:
        if bundle.declared is None:
            from perceptlab.server.planning import choice_analysis

            design, data = bundle.design, bundle.screened.data
            if data.empty:
                raise ValueError("no responses to analyse yet")
            result = choice_analysis.analysed(design, data)
            html = choice_analysis.report_html(design, data, result)
            results = choice_analysis.report_json(result, bundle.screened.excluded).encode()
            numbers = bundle_numbers.choice_numbers(result)
            options = choice_analysis.report_options(design)
            script = bundle_r.choice_script(bundle.slug, responses, options, checks)
        else:
            from perceptlab.analysis.report.html import to_html
            from perceptlab.server.planning import reports

            declared = bundle.declared
            if declared.screened.data.empty:
                raise ValueError("no responses to analyse yet")
            result = reports.analysed(declared)
            frame = reports.analysed_frame(declared)
            axis = reports.scale_range(declared.design, declared.call.get("dv", "response"))
            html = to_html(result, data=frame, title=declared.design.title, scale_range=axis)
            results = _json(result)
            numbers = bundle_numbers.rating_numbers(result)
            levels = {factor.name: list(factor.levels) for factor in declared.design.factors}
            script = bundle_r.ratings_script(bundle.slug, responses, declared.call, levels, checks)
    except ValueError as error:
        note = f"The report was not made: {error}."
        out["analysis/NOT-ANALYSED.txt"] = (note + "\n").encode()
        return out, None, note
    out["analysis/report.html"] = html.encode("utf-8")
    out["analysis/results.json"] = results
    out["analysis/numbers.tsv"] = bundle_numbers.to_tsv(numbers).encode()
    out["analysis/analysis.R"] = script.encode("utf-8")
    return out, numbers, ""


WHAT = {
    "README.md": "this file",
    "dataset_description.json": "the Psych-DS metadata (schema.org Dataset): every column of "
    "every data file, described",
    "CHANGES.md": "the design's versions and when each was first served",
    "materials/clips.csv": "the clip manifest: per version, each clip's stimulus ids, file, the "
    "first 32 hex digits of its SHA-256 and its published name",
    "preregistration/lock.json": "the preregistration lock (design text, analysis and exclusion "
    "rules under one SHA-256) and whether this bundle's analysis follows it",
    "analysis/exclusions.csv": "the participants left out, with the reasons (the design's "
    "exclusion rules and the experimenter's decisions)",
    "analysis/report.html": "perceptlab's report of the declared analysis (self-contained HTML)",
    "analysis/results.json": "the report's tables as JSON",
    "analysis/numbers.tsv": "every number of the report, keyed as analysis.R prints them",
    "analysis/analysis.R": "the declared analysis in R, on this bundle's data",
    "analysis/NOT-ANALYSED.txt": "why there is no report yet",
}


def files(bundle: Bundle) -> dict[str, File]:
    """Every file of the bundle by its path in it (computes the report: seconds)."""
    slug, design, parts = bundle.slug, bundle.design, bundle.parts
    out: dict[str, File] = {}
    meta = description(slug, design, parts, bundle.versions[-1].number)
    out["dataset_description.json"] = _json(meta)
    for table in parts:
        # Exact: the dataset is for programs, not a spreadsheet (spreadsheet.py).
        text = to_csv(list(table.columns), table.rows, exact=True)
        out[f"data/{file_name(slug, table.name)}"] = text.encode("utf-8")
    for version in bundle.versions:
        out[f"materials/design-v{version.number}.yaml"] = version.text.encode("utf-8")
    changes = [f"- version {v.number}: {v.created_at:%Y-%m-%d %H:%M} UTC" for v in bundle.versions]
    out["CHANGES.md"] = ("# Design versions\n\n" + "\n".join(changes) + "\n").encode()
    out["materials/clips.csv"] = clip_manifest(bundle)
    for name, path in bundle.clips:
        out[f"clips/{name}"] = path
    out["preregistration/lock.json"] = _json(
        {"follows_lock": bundle.preregistration, "lock": bundle.lock}
    )
    excluded = [[e["participant"], e["reason"]] for e in bundle.screened.excluded]
    out["analysis/exclusions.csv"] = _csv(["participant", "reason"], excluded)
    analysis, _numbers, note = _analysis(bundle)
    out.update(analysis)
    what = {path: WHAT[path] for path in WHAT if path in out or path == "README.md"}
    what |= {f"data/{file_name(slug, t.name)}": f"the {t.name} table (Psych-DS)" for t in parts}
    what["materials/design-vN.yaml"] = "the text of each design version (YAML and stimulus CSV)"
    if bundle.clips:
        what["clips/"] = "the clips, under their published (content-hash) names"
    from perceptlab.server.data.bundle_readme import readme

    lock_line = bundle.preregistration.get("message", "not preregistered")
    text = readme(
        slug,
        design.title,
        parts,
        what,
        lock_line + (f". {note}" if note else ""),
        design.trial == "choice",
        bundle.with_panel_ids,
    )
    out["README.md"] = text.encode("utf-8")
    return out


def write_bundle(bundle: Bundle, out: Path) -> Path:
    """Write the bundle into the folder `out` (created), or as a zip file when `out` ends in
    ``.zip``; return `out`."""
    out = Path(out)
    if out.suffix.lower() == ".zip":
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_bytes(bundle_zip_bytes(bundle, folder=out.stem))
        return out
    for path, content in files(bundle).items():
        target = out / path
        target.parent.mkdir(parents=True, exist_ok=True)
        if isinstance(content, Path):
            import shutil

            shutil.copyfile(content, target)
        else:
            target.write_bytes(content)
    return out


def bundle_zip_bytes(bundle: Bundle, folder: str | None = None) -> bytes:
    """The bundle as a zip file in memory, its files under `folder`/ (default SLUG-bundle)."""
    folder = folder or f"{bundle.slug}-bundle"
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w", compression=zipfile.ZIP_DEFLATED) as archive:
        for path, content in files(bundle).items():
            if isinstance(content, Path):  # clips are compressed already
                archive.write(content, f"{folder}/{path}", compress_type=zipfile.ZIP_STORED)
            else:
                archive.writestr(f"{folder}/{path}", content)
    return buffer.getvalue()
