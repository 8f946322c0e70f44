"""An experiment's data as a Psych-DS dataset (`perceptlab export SLUG --format psych-ds -o DIR`).

Psych-DS (https://psych-ds.github.io/) asks for a `dataset_description.json` at the root, a
schema.org `Dataset` in JSON-LD with `name`, `description` and `variableMeasured` listing every
column of every data file, and CSV data files under `data/` named by keywords,
``key-value(_key-value)*_data.csv``. The dataset written here:

- ``data/study-SLUG_description-responses_data.csv``: the tidy export (`export.py`), one row per
  response;
- ``..._description-trials_data.csv``: every scheduled trial, answered or not;
- ``..._description-participants_data.csv``: one row per session (between cell, times,
  completion, calibration, device, panel ids, flags; `export_tables.PARTICIPANT_SOURCES`);
- ``..._description-events_data.csv``: the page's events (focus lost, clip errors, ...);
- ``materials/design-vN.yaml``: the text of each design version; ``README.md`` documents each
  file's columns and ``CHANGES.md`` lists the versions.

`variableMeasured` is made from the same column lists the files are written from (each a
``PropertyValue`` with its description; the rating's with the scale's range). SLUG keeps only
its letters and digits in file names (a keyword's value is alphanumeric); the slug itself is in
the metadata.
"""

from __future__ import annotations

import re
from datetime import UTC, datetime
from pathlib import Path

from perceptlab.server.data.export import describe, export_rows, latest_design
from perceptlab.server.data.export_tables import (
    Table,
    events_table,
    participants_table,
    trials_table,
)
from perceptlab.server.data.spreadsheet import to_csv
from perceptlab.server.design.schema import Design, LikertScale, SliderScale
from perceptlab.server.store.models import Experiment, ExperimentVersion
from sqlalchemy import select
from sqlalchemy.orm import Session

CONTEXT = "http://schema.org/"
FILE_PATTERN = re.compile(r"([a-z]+-[a-zA-Z0-9]+)(_[a-z]+-[a-zA-Z0-9]+)*_data\.csv")


def tables(session: Session, slug: str, include_pilot: bool = False) -> list[Table]:
    """The dataset's tables: responses, trials, participants, events (pilot sessions in each
    only with `include_pilot`)."""
    columns, rows = export_rows(session, slug, include_pilot=include_pilot)
    docs = describe(columns)
    responses = Table("responses", {name: docs[name] for name in columns}, rows)
    return [
        responses,
        trials_table(session, slug, include_pilot),
        participants_table(session, slug, include_pilot),
        events_table(session, slug, include_pilot),
    ]


def file_name(slug: str, table: str) -> str:
    """``study-<slug's letters and digits>_description-<table>_data.csv``."""
    name = f"study-{re.sub(r'[^A-Za-z0-9]', '', slug)}_description-{table}_data.csv"
    if not FILE_PATTERN.fullmatch(name):  # e.g. a slug with no letter or digit
        raise ValueError(f"slug: '{slug}' gives no Psych-DS file name")
    return name


def variables(design: Design, parts: list[Table]) -> list[dict]:
    """`variableMeasured`: each column once, described; where a name means something else in
    another file (e.g. ``received_at``), each file's meaning is given."""
    meanings: dict[str, dict[str, str]] = {}
    for table in parts:
        for name, doc in table.columns.items():
            meanings.setdefault(name, {})[table.name] = doc
    out = []
    for name, by_table in meanings.items():
        files_of: dict[str, list[str]] = {}  # each meaning -> the files where it holds
        for table, doc in by_table.items():
            files_of.setdefault(doc, []).append(table)
        text = (
            next(iter(files_of))
            if len(files_of) == 1
            else "; ".join(f"in {', '.join(files)}: {doc}" for doc, files in files_of.items())
        )
        variable = {"@type": "PropertyValue", "name": name, "description": text}
        named = {scale.name: scale for scale in design.scales or []}
        if name == "response" or name in named:
            variable.update(_scale_range(named.get(name, design.first_scale)))
        out.append(variable)
    return out


def _scale_range(scale: LikertScale | SliderScale) -> dict:
    low, high = scale.bounds
    if isinstance(scale, LikertScale):
        return {"minValue": low, "maxValue": high, "unitText": f"{scale.points}-point"}
    return {"minValue": low, "maxValue": high}


def description(slug: str, design: Design, parts: list[Table], version: int) -> dict:
    choice = design.trial == "choice"
    what = "Choices between two clips" if choice else "Ratings"
    keyword = "two-alternative forced choice" if choice else "perceptual rating"
    return {
        "@context": CONTEXT,
        "@type": "Dataset",
        "name": design.title,
        "description": design.description
        or f"{what} of the perceptlab experiment '{slug}', with every scheduled trial, "
        "the participants and the page's events.",
        "identifier": slug,
        "version": str(version),
        "dateCreated": datetime.now(UTC).isoformat(timespec="seconds").replace("+00:00", "Z"),
        "keywords": [keyword, "perceptlab", slug],
        "variableMeasured": variables(design, parts),
    }


def write_dataset(
    session: Session, slug: str, out: Path, include_pilot: bool = False
) -> list[Path]:
    """Write the dataset into ``out`` (created if needed); return the files written."""
    import json

    design = latest_design(session, slug)
    parts = tables(session, slug, include_pilot)
    versions = session.execute(
        select(ExperimentVersion.number, ExperimentVersion.created_at, ExperimentVersion.text)
        .join(Experiment)
        .where(Experiment.slug == slug)
        .order_by(ExperimentVersion.number)
    ).all()
    (out / "data").mkdir(parents=True, exist_ok=True)
    (out / "materials").mkdir(exist_ok=True)
    written = []
    meta = description(slug, design, parts, versions[-1].number)
    path = out / "dataset_description.json"
    path.write_text(json.dumps(meta, indent=1, ensure_ascii=False) + "\n", encoding="utf-8")
    written.append(path)
    for table in parts:
        path = out / "data" / file_name(slug, table.name)
        # Exact: the dataset is for programs, not a spreadsheet (spreadsheet.py).
        text = to_csv(list(table.columns), table.rows, exact=True)
        path.write_text(text, encoding="utf-8")
        written.append(path)
    for number, _created, text in versions:
        path = out / "materials" / f"design-v{number}.yaml"
        path.write_text(text, encoding="utf-8")
        written.append(path)
    written.append(_write(out / "README.md", _readme(slug, design, parts)))
    changes = [f"- version {n}: {created:%Y-%m-%d %H:%M} UTC" for n, created, _ in versions]
    written.append(_write(out / "CHANGES.md", "# Design versions\n\n" + "\n".join(changes) + "\n"))
    return written


def _write(path: Path, text: str) -> Path:
    path.write_text(text, encoding="utf-8")
    return path


def _readme(slug: str, design: Design, parts: list[Table]) -> str:
    lines = [f"# {design.title}", "", f"The data of the perceptlab experiment `{slug}`.", ""]
    for table in parts:
        lines += [f"## data/{file_name(slug, table.name)} ({len(table.rows)} rows)", ""]
        lines += [f"- `{name}`: {doc}" for name, doc in table.columns.items()]
        lines.append("")
    lines.append("`materials/` holds the text of each design version (YAML and stimulus CSV).")
    return "\n".join(lines) + "\n"
