"""The rules of the Psych-DS schema, applied to an exported dataset: :func:`psychds_problems`.

No Psych-DS validator installs here (the reference validator is a Deno program; the npm
registry has no `psychds-validator`), so this applies the rules its schema states:
psych-ds/psychds-validator, `src/setup/defaultSchema.json` (`rules.files.common.core`,
`rules.files.tabular_data.data.Datafile`, `rules.compiled_metadata.CompiledMetadata`,
`rules.errors`), with the CSV rules of `src/files/csv.ts` and the column rule of
`src/schema/context.ts` (`loadValidColumns`: a `variableMeasured` entry is a string or an
object whose `name` is the column). Each problem carries the validator's issue code.
"""

from __future__ import annotations

import csv
import io
import json
import re
from pathlib import Path

# Psych-DS keywords (defaultSchema.json, meta.context.context.keywords; others only warn)
KEYWORDS = {"study", "site", "subject", "session", "task", "condition", "trial", "stimulus"}
KEYWORDS |= {"description"}
FILE_REGEX = r"([a-z]+-[a-zA-Z0-9]+)(_[a-z]+-[a-zA-Z0-9]+)*_data\.csv"  # Datafile.fileRegex
REQUIRED = ("name", "description", "variableMeasured")  # CompiledMetadata.fields "required"
# The properties this export uses, each a schema.org property of its type
# (https://schema.org/Dataset, https://schema.org/PropertyValue): the validator warns of others.
DATASET_PROPERTIES = {"name", "description", "identifier", "version", "dateCreated"}
DATASET_PROPERTIES |= {"keywords", "variableMeasured"}
PROPERTY_VALUE_PROPERTIES = {"name", "description", "minValue", "maxValue", "unitText"}


def psychds_problems(root: Path) -> list[tuple[str, str]]:
    """(issue code, where) for every rule of the Psych-DS schema the dataset breaks."""
    problems: list[tuple[str, str]] = []
    meta_path = root / "dataset_description.json"
    meta: dict = {}
    if not meta_path.is_file():
        problems.append(("MISSING_DATASET_DESCRIPTION", "/"))
    else:
        try:
            meta = json.loads(meta_path.read_bytes().decode("utf-8"))
        except UnicodeDecodeError:
            problems.append(("JSON_ENCODING_ERROR", meta_path.name))
        except json.JSONDecodeError:
            problems.append(("JSON_INVALID", meta_path.name))
    if meta:
        if meta.get("@context") not in ("http://schema.org/", "https://schema.org/"):
            problems.append(("UNKNOWN_NAMESPACE", "@context"))
        if "@type" not in meta:
            problems.append(("MISSING_DATASET_TYPE", "@type"))
        elif meta["@type"] != "Dataset":
            problems.append(("INCORRECT_DATASET_TYPE", "@type"))
        problems += [("JSON_KEY_REQUIRED", key) for key in REQUIRED if key not in meta]
        problems += [
            ("INVALID_SCHEMAORG_PROPERTY", key)
            for key in meta
            if not key.startswith("@") and key not in DATASET_PROPERTIES
        ]
    valid_columns = set()
    for variable in meta.get("variableMeasured", []):
        if isinstance(variable, str):
            valid_columns.add(variable)
            continue
        if "@type" not in variable:
            problems.append(("OBJECT_TYPE_MISSING", str(variable.get("name"))))
        problems += [
            ("INVALID_SCHEMAORG_PROPERTY", f"variableMeasured.{key}")
            for key in variable
            if not key.startswith("@") and key not in PROPERTY_VALUE_PROPERTIES
        ]
        if "name" in variable:
            valid_columns.add(variable["name"])
    data = root / "data"
    if not data.is_dir():
        problems.append(("MISSING_DATA_DIRECTORY", "/data"))
        return problems
    datafiles = []
    for path in sorted(data.rglob("*.csv")):
        if not re.fullmatch(FILE_REGEX, path.name):
            problems.append(("FILENAME_KEYWORD_FORMATTING_ERROR", path.name))
            continue
        datafiles.append(path)
        keys = {pair.split("-")[0] for pair in path.name.removesuffix("_data.csv").split("_")}
        problems += [("FILENAME_UNOFFICIAL_KEYWORD_WARNING", k) for k in keys - KEYWORDS]
        problems += _csv_problems(path, valid_columns)
    if not datafiles:
        problems.append(("MISSING_DATAFILE", "/data"))
    return problems


def _csv_problems(path: Path, valid_columns: set[str]) -> list[tuple[str, str]]:
    try:
        rows = list(csv.reader(io.StringIO(path.read_bytes().decode("utf-8"), newline="")))
    except (UnicodeDecodeError, csv.Error):
        return [("CSV_FORMATTING_ERROR", path.name)]
    header = rows[0] if rows else []
    if not header:
        return [("CSV_HEADER_MISSING", path.name)]
    problems = []
    if len(set(header)) != len(header):
        problems.append(("CSV_HEADER_REPEATED", path.name))
    problems += [
        ("CSV_HEADER_LENGTH_MISMATCH", f"{path.name}:{number}")
        for number, row in enumerate(rows[1:], start=2)
        if len(row) != len(header)
    ]
    if "row_id" in header:
        ids = [row[header.index("row_id")] for row in rows[1:]]
        if len(set(ids)) != len(ids):
            problems.append(("ROWID_VALUES_NOT_UNIQUE", path.name))
    problems += [
        ("CSV_COLUMN_MISSING_FROM_METADATA", f"{path.name}:{name}")
        for name in header
        if name not in valid_columns
    ]
    return problems
