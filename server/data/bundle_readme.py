"""The README of a replication bundle (`bundle.py`): what each file is and how to rerun it."""

from __future__ import annotations

from perceptlab.server.data.export_tables import Table

# The versions analysis.R was checked with (Debian's R packages; tests/server/data/
# test_bundle_r.py runs it on simulated data of the demo and the thesis designs).
CHECKED_WITH = {
    "R": "4.2.2",
    "afex": "1.2.1",
    "emmeans": "1.8.4.1",
    "car": "3.1.1",
    "lmerTest": "3.1.3",
    "lme4": "1.1.31",
    "pbkrtest": "0.5.2",
}


def perceptlab_version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("perceptlab")
    except PackageNotFoundError:  # a source checkout that was never installed
        return "(source)"


def readme(
    slug: str,
    title: str,
    parts: list[Table],
    files: dict[str, str],
    lock_message: str,
    choice: bool,
    with_panel_ids: bool,
) -> str:
    """The bundle's README.md. ``files``: each file's path and what it is; ``parts``: the data
    tables, whose columns are documented at the end (as the Psych-DS export documents them)."""
    lines = [
        f"# {title}: replication bundle",
        "",
        f"The data, materials, preregistration and analysis of the perceptlab experiment "
        f"`{slug}` (perceptlab {perceptlab_version()}). The folder is a Psych-DS dataset "
        "(`dataset_description.json`, `data/`): the other folders are beside it.",
        "",
        f"Preregistration: {lock_message}.",
        "",
        "## Files",
        "",
        *[f"- `{path}`: {what}" for path, what in files.items()],
        "",
        "## Rerunning the analysis",
        "",
        "In this folder:",
        "",
        "    Rscript analysis/analysis.R",
        "",
        "prints each number of `analysis/report.html` as a line `NUMBER<TAB>key<TAB>value`; "
        "`analysis/numbers.tsv` holds perceptlab's value of each key. The script reads "
        "`data/` and `analysis/exclusions.csv` (the participants the design's exclusion rules "
        "and the experimenter's decisions left out, with the reasons) and nothing else: "
        "practice and catch trials are dropped, "
        + (
            "the choice trials' tests and psychometric fits recomputed."
            if choice
            else "trials averaged per participant and cell (a participant without every "
            "within cell is left out, as afex does), and the declared model fitted."
        ),
        "",
        "It also applies the design's exclusion rules again to `data/` (and the decisions "
        "recorded there) and prints whom they leave out as `EXCLUDED<TAB>participant<TAB>reason` "
        "lines, with a warning where that differs from `analysis/exclusions.csv`.",
        "",
    ]
    if choice:
        lines += [
            "Not recomputed in R: the bootstrap intervals of the thresholds (resampling: "
            "another random stream gives other bounds) and the Bradley-Terry scale values. "
            "R's base `stats` is all the script needs.",
            "",
        ]
    else:
        lines += [
            "R packages: afex (aov_ez, with car), emmeans, and for a mixed model lmerTest "
            "(lme4) with pbkrtest for Kenward-Roger df. Debian: `apt-get install r-cran-afex "
            "r-cran-emmeans r-cran-lmertest r-cran-pbkrtest`; elsewhere "
            '`install.packages(c("afex", "emmeans", "lmerTest", "pbkrtest"))`.',
            "",
        ]
    checked = ", ".join(f"{name} {version}" for name, version in CHECKED_WITH.items())
    lines += [
        f"Checked with: {checked}. The script prints the versions it ran with (`VERSION` "
        "lines). Agreement expected: 1e-6 relative for the ANOVA, post hocs, contrasts, "
        "descriptives and binomial tests, 1e-4 for a mixed model (lme4's optimiser), 5e-3 "
        "for Tukey-adjusted p at few df (R's ptukey).",
        "",
        "## Participants",
        "",
        "Participants are numbers. "
        + (
            "The panel's ids (`client_id` and the panel's URL parameters) are included, as "
            "asked for (--with-panel-ids)."
            if with_panel_ids
            else "The panel's ids (`client_id` and the panel's URL parameters) are left out; "
            "`perceptlab bundle --with-panel-ids` keeps them."
        ),
        "",
        "## Columns",
        "",
    ]
    from perceptlab.server.data.psychds import file_name

    for table in parts:
        lines += [f"### data/{file_name(slug, table.name)} ({len(table.rows)} rows)", ""]
        lines += [f"- `{name}`: {doc}" for name, doc in table.columns.items()]
        lines.append("")
    return "\n".join(lines)
