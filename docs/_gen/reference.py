"""Writes the reference pages from the code, each time the site is built (mkdocs-gen-files).

Nothing in reference/ is written by hand, except its index page:

- reference/cli.md: the `perceptlab` command, walked from its argparse parser;
- reference/design-schema.md (and design.schema.json): from the JSON Schema that
  `perceptlab schema` prints;
- reference/export-columns.md: from the column documentation that `perceptlab export --columns`
  prints;
- reference/settings.md: from the pydantic Settings every command and the server read;
- reference/analysis.md: one mkdocstrings entry per name in `perceptlab.analysis.__all__`;
- reference/participant-api.md: from the participant routes' OpenAPI, by FastAPI;
- explanation/benchmarks.md and reference/stimuli.md: bench/README.md and stimuli/README.md.

Each function is looked up where the `perceptlab` command imports it from (read from the
command's source), so the pages follow the code when modules move.
"""

from __future__ import annotations

import importlib
import importlib.util
import inspect
import json
import os
import re
import sys
from pathlib import Path

import mkdocs_gen_files

sys.path.insert(0, str(Path(__file__).parent))  # the pieces beside this script
from cli_page import cli_page  # noqa: E402
from pieces import ROOT, cli_imports, code, first_attribute, md, source_note  # noqa: E402

os.environ["COLUMNS"] = "92"  # argparse wraps usage lines to this width


# --- the design schema -----------------------------------------------------------------------


def _type(schema: dict) -> str:
    if "$ref" in schema:
        name = schema["$ref"].rsplit("/", 1)[-1]
        return f"[{name}](#{name.lower()})"
    if "anyOf" in schema or "oneOf" in schema:
        options = [s for s in schema.get("anyOf", schema.get("oneOf", []))]
        return " or ".join(_type(s) for s in options)
    if "const" in schema:
        return code(json.dumps(schema["const"]))
    if "enum" in schema:
        return " \\| ".join(code(json.dumps(v)) for v in schema["enum"])
    kind = schema.get("type")
    if kind == "array":
        items = schema.get("items")
        inner = _type(items) if items else "any"
        if "prefixItems" in schema:
            inner = ", ".join(_type(s) for s in schema["prefixItems"])
            return f"list [{inner}]"
        return f"list of {inner}"
    if kind == "object":
        values = schema.get("additionalProperties")
        if isinstance(values, dict):
            return f"map of {_type(values)}"
        return "map"
    if isinstance(kind, list):
        return " or ".join(kind)
    return kind or "any"


CONSTRAINTS = {
    "minimum": "≥ {}",
    "exclusiveMinimum": "> {}",
    "maximum": "≤ {}",
    "exclusiveMaximum": "< {}",
    "minLength": "at least {} characters",
    "maxLength": "at most {} characters",
    "minItems": "items: at least {}",
    "maxItems": "items: at most {}",
    "pattern": "matches {}",
}


def _constraints(schema: dict) -> list[str]:
    found = []
    for part in [schema, *schema.get("anyOf", []), schema.get("items") or {}]:
        for key, text in CONSTRAINTS.items():
            if key in part:
                value = code(part[key]) if key == "pattern" else part[key]
                fact = text.format(value)
                if fact not in found:
                    found.append(fact)
    return found


def _object_table(name: str, schema: dict) -> str:
    out = [f"### {name} {{#{name.lower()}}}\n\n"]
    if schema.get("description"):
        out.append(md(schema["description"]) + "\n\n")
    properties = schema.get("properties", {})
    if not properties:
        out.append(f"Type: {_type(schema)}.\n\n")
        return "".join(out)
    required = set(schema.get("required", []))
    out.append("| key | type | default | meaning |\n|---|---|---|---|\n")
    for key, field in properties.items():
        default = "*required*" if key in required else ""
        if "default" in field:
            default = code(json.dumps(field["default"], ensure_ascii=False))
        meaning = md(field.get("description", ""))
        facts = _constraints(field)
        if facts:
            meaning = f"{meaning} ({'; '.join(facts)})" if meaning else "; ".join(facts)
        out.append(f"| `{key}` | {_type(field)} | {default} | {meaning} |\n")
    if schema.get("additionalProperties") is False:
        out.append("\nNo other key is allowed.\n")
    out.append("\n")
    return "".join(out)


def schema_page() -> tuple[str, str]:
    json_schema, where = first_attribute(
        [*cli_imports("json_schema"), "perceptlab.server.design.schema"], "json_schema"
    )
    schema = json_schema()
    text = json.dumps(schema, indent=1) + "\n"
    top = {key: value for key, value in schema.items() if key != "$defs"}
    out = [
        "# The design file\n\n",
        source_note(f"`{where}.json_schema()`, which `perceptlab schema` prints"),
        "A design is one YAML file (see [Write a first design](../tutorial/first-design.md)). "
        "These tables list every key it may have; [design.schema.json](design.schema.json) is "
        "the same schema as JSON, for editors "
        "(see [Check designs in your editor](../how-to/editor-schema.md)). "
        "`perceptlab validate FILE` checks a design against it and against the rules a "
        "schema cannot say (every clip exists, levels match the factors, ...).\n\n",
        "## The design {#design}\n\n",
        _object_table("Design", top).split("\n", 2)[2],
        "## Its parts\n\n",
    ]
    for name, part in sorted(schema.get("$defs", {}).items()):
        out.append(_object_table(name, part))
    return "".join(out), text


# --- the export columns ----------------------------------------------------------------------


def export_page() -> str:
    column_docs, where = first_attribute(
        ["perceptlab.server.data.export", "perceptlab.server.data.export"], "column_docs"
    )
    placeholders = {
        "FACTOR": "one column per factor",
        "SCALE": "one column per scale (designs with `scales:` only)",
        "PANEL_PARAMETER": "one column per panel parameter",
    }
    rating = column_docs(["FACTOR"], ["PANEL_PARAMETER"], ["SCALE"], False)
    choice = column_docs(["FACTOR"], ["PANEL_PARAMETER"], [], True)
    out = [
        "# Export columns\n\n",
        source_note(
            f"`{where}.column_docs()`, whose text `perceptlab export SLUG --columns` prints"
        ),
        "`perceptlab export SLUG` writes one row per response, with these columns in this "
        "order. Names in capitals stand for several columns: ",
        "; ".join(f"`{k}` {v}" for k, v in placeholders.items()),
        " (the panel's parameters are those of the design's `recruitment:`, e.g. "
        "`PROLIFIC_PID, STUDY_ID, SESSION_ID` or `workerId, assignmentId, hitId`). "
        "`perceptlab export SLUG --columns` lists the columns of one experiment's export, "
        "with its own factors, scales and panel parameters.\n\n",
        "## A rating design\n\n| # | column | what it holds |\n|---|---|---|\n",
    ]
    for number, (name, doc) in enumerate(rating.items(), 1):
        out.append(f"| {number} | `{name}` | {md(doc)} |\n")
    out.append(
        "\n## A choice design\n\nA design with `trial: choice` has these columns after the "
        "trial's; a rating design's export has none of them.\n\n"
        "| # | column | what it holds |\n|---|---|---|\n"
    )
    for number, (name, doc) in enumerate(choice.items(), 1):
        if name in rating:
            continue
        out.append(f"| {number} | `{name}` | {md(doc)} |\n")
    out.append(
        "\nThe [Psych-DS dataset](../how-to/psych-ds.md) holds the same responses file, with "
        "the trials, participants and events files beside it; its own `README.md` documents "
        "each file's columns for that experiment.\n"
    )
    return "".join(out)


# --- the settings ----------------------------------------------------------------------------


def settings_page() -> str:
    settings, where = first_attribute(["perceptlab.server.config"], "Settings")
    prefix = settings.model_config.get("env_prefix", "")
    out = [
        "# Settings\n\n",
        source_note(f"`{where}.Settings`"),
        "The server and every command read these once from the environment (and from a "
        "`.env` file in the working folder, if there is one). Lists are written as JSON, e.g. "
        "`PERCEPTLAB_FRAME_ANCESTORS='[\"https://worker.mturk.com\"]'`.\n\n"
        "| variable | type | default | meaning |\n|---|---|---|---|\n",
    ]
    for name, field in settings.model_fields.items():
        alias = field.validation_alias
        names = list(getattr(alias, "choices", None) or []) or [f"{prefix}{name}".upper()]
        default = field.get_default(call_default_factory=True)
        shown = "" if default is None else code(json.dumps(default, default=str))
        annotation = field.annotation
        kind = annotation.__name__ if isinstance(annotation, type) else str(annotation)
        kind = kind.replace("typing.", "").replace("pathlib.", "")
        facts = [
            f"{type(m).__name__.lower()} {getattr(m, type(m).__name__.lower(), '')}"
            for m in field.metadata
            if type(m).__name__ in ("Ge", "Gt", "Le", "Lt")
        ]
        symbols = {"ge": "≥", "gt": ">", "le": "≤", "lt": "<"}
        facts = [f"{symbols[f.split()[0]]} {f.split()[1]}" for f in facts]
        meaning = md(field.description)
        if facts:
            meaning = f"{meaning} ({', '.join(facts)})" if meaning else ", ".join(facts)
        out.append(
            f"| {' or '.join(code(n) for n in names)} | {code(kind)} | {shown} | {meaning} |\n"
        )
    out.append(
        "\nBesides these: `FORWARDED_ALLOW_IPS` (the proxies `perceptlab serve` trusts, as "
        "`--forwarded-allow-ips`), `WORKERS` (the uvicorn workers of the Docker image), "
        "`PROLIFIC_API_TOKEN` and `PROLIFIC_API_URL` (`perceptlab prolific`), "
        "`PERCEPTLAB_TEST_POSTGRES_URL` (the tests' PostgreSQL) and "
        "`WATCHFILES_FORCE_POLLING=1` (watching designs on network file systems).\n"
    )
    return "".join(out)


# --- the analysis API ------------------------------------------------------------------------


def analysis_page() -> str:
    analysis = importlib.import_module("perceptlab.analysis")
    out = [
        "# perceptlab.analysis\n\n",
        source_note(
            "the docstrings of the names in `perceptlab.analysis.__all__`, by mkdocstrings"
        ),
        "Import every name below from the package, e.g. `from perceptlab.analysis import "
        "rm_anova` (the names load on first use). How the tests and the statistics are "
        "chosen is under [Statistics](../explanation/statistics.md); "
        "[Use the analysis as a library](../how-to/analysis-library.md) shows them at work.\n\n",
        "| name | defined in | summary |\n|---|---|---|\n",
    ]
    entries = []
    for name in analysis.__all__:
        obj = getattr(analysis, name)
        if inspect.ismodule(obj):  # a name shadowed by its own module, once that is imported
            obj = getattr(obj, name)
        module = obj.__module__
        doc = (obj.__doc__ or "").strip().split("\n\n")[0]
        out.append(f"| [`{name}`](#{name.lower()}) | `{module}` | {md(doc)} |\n")
        entries.append(
            f"## `{name}` {{#{name.lower()}}}\n\n"
            f"::: {module}.{name}\n"
            "    options:\n"
            "      show_root_heading: false\n"
            "      heading_level: 3\n\n"
        )
    out.append("\n")
    return "".join(out + entries)


# --- the participant API ---------------------------------------------------------------------


def api_page() -> str:
    import pkgutil

    from fastapi import FastAPI

    package = importlib.import_module("perceptlab.server.http.routes")
    app = FastAPI()
    for info in pkgutil.iter_modules(package.__path__):
        module = importlib.import_module(f"{package.__name__}.{info.name}")
        if hasattr(module, "router"):
            app.include_router(module.router)
    spec = app.openapi()
    schemas = spec.get("components", {}).get("schemas", {})
    out = [
        "# The participant API\n\n",
        source_note(f"the routes of `{package.__name__}` and their pydantic shapes, by FastAPI"),
        "The participant's page talks to this JSON API, and so do simulated participants "
        "(`perceptlab simulate`). How a session runs through it is told under "
        "[Architecture](../explanation/architecture.md#the-participant-api); every error is "
        "one JSON shape naming the field, and a refused request stores nothing. The dashboard's "
        "routes (`/admin/...`) and the HTML pages are not part of this API.\n\n",
        "| request | what it does |\n|---|---|\n",
    ]
    sections = []
    for path, operations in spec["paths"].items():
        for method, operation in operations.items():
            summary = operation.get("summary", "")
            anchor = re.sub(r"[^a-z0-9]+", "-", f"{method} {path}".lower()).strip("-")
            description = (operation.get("description") or "").strip()
            first = description.split("\n\n")[0]
            out.append(f"| [`{method.upper()} {path}`](#{anchor}) | {md(first) or md(summary)} |\n")
            section = [f"### `{method.upper()} {path}` {{#{anchor}}}\n\n"]
            if description:
                section.append(md(description) + "\n\n")
            body = operation.get("requestBody", {}).get("content", {}).get("application/json")
            if body:
                section.append(f"Body: {_type(body['schema']).replace('(#', '(#shape-')}.\n\n")
            reply = operation.get("responses", {})
            for status, answer in reply.items():
                if status.startswith("2"):
                    content = answer.get("content", {}).get("application/json")
                    shape = (
                        _type(content["schema"]).replace("(#", "(#shape-") if content else "no body"
                    )
                    section.append(f"Reply {status}: {shape}.\n\n")
            sections.append("".join(section))
    out.append("\n## Requests\n\n")
    out += sections
    out.append("## Shapes\n\n")
    for name, schema in sorted(schemas.items()):
        if name in ("HTTPValidationError", "ValidationError"):
            continue
        table = _object_table(name, schema)
        table = table.replace(f"{{#{name.lower()}}}", f"{{#shape-{name.lower()}}}", 1)
        sections_fixed = re.sub(r"\]\(#([a-z0-9]+)\)", r"](#shape-\1)", table)
        out.append(sections_fixed)
    return "".join(out)


pages = {
    "reference/cli.md": cli_page(),
    "reference/export-columns.md": export_page(),
    "reference/settings.md": settings_page(),
    "reference/analysis.md": analysis_page(),
    "reference/participant-api.md": api_page(),
}
schema_markdown, schema_json = schema_page()
pages["reference/design-schema.md"] = schema_markdown
pages["reference/design.schema.json"] = schema_json
for source, page, what in [
    ("bench/README.md", "explanation/benchmarks.md", "the benchmarks' log, beside them in bench/"),
    ("stimuli/README.md", "reference/stimuli.md", "the stimulus library's own documentation"),
]:
    title, _, rest = (ROOT / source).read_text(encoding="utf-8").partition("\n")
    note = (
        f'!!! note "{source}"\n    This page is `{source}`, {what}, as the site is built. '
        "Edit that file.\n"
    )
    pages[page] = f"{title}\n\n{note}\n{rest}"

for path, text in pages.items():
    with mkdocs_gen_files.open(path, "w") as page:
        page.write(text)
