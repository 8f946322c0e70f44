"""`perceptlab methods`: the Method and Results text of the demo and the thesis designs, its
numbers checked against the report's own result.

The rating designs' data are stored as the server stores a session (an experiment version of
the design file, participants, their scheduled trials and responses: helpers/bundles.py), from
the design's `simulate:` model or, where it has none, a model with an effect of its first
within factor; one more participant leaves without completing, so the exclusion rules have a
reason to give.
The numbers of the text are parsed back and compared with the unrounded numbers of the
report's result (`reports.analysed`, the object `perceptlab analyze SLUG` prints) at the
rounding the text prints them to.
"""

from __future__ import annotations

import re

import pytest
from helpers.bundles import stored_study
from helpers.paths import EXPERIMENTS
from perceptlab.analysis.report import apa
from perceptlab.analysis.report.text import to_text
from perceptlab.server.data.methods import analysed, gathered, methods_text, written
from perceptlab.server.design.loading import load_design
from perceptlab.server.design.schema import Design
from perceptlab.server.store.db import make_engine, make_sessionmaker


def store_study(
    url: str, name: str, participants: int | None = None, seed: int = 3, folder=EXPERIMENTS
) -> Design:
    """The design file `name` (in `folder`) stored as version 1 with its simulated sessions
    (helpers/bundles.py), one more participant leaving without completing; the design."""
    path = folder / f"{name}.yaml"
    stored_study(url, path, participants, seed=seed, left_out=("unfinished",))
    return load_design(path, check_files=False).design


def _text_and_result(url: str, slug: str, fmt: str = "md") -> tuple[str, dict, object]:
    with make_sessionmaker(make_engine(url))() as session:
        facts = gathered(session, slug)
    result = analysed(facts)
    return written(facts, result, fmt), result, facts


NUMBER = r"-?\d*\.?\d+"
TEST = re.compile(
    rf"F\((?P<df1>{NUMBER}), (?P<df2>{NUMBER})\) = (?P<F>{NUMBER}), "
    rf"p (?P<rel>[<=]) (?P<p>{NUMBER})(?:, η²G = (?P<ges>{NUMBER}))?"
)
COMPARISON = re.compile(
    rf"^- (?P<contrast>.+?): (?P<symbol>[Δψ]) = (?P<estimate>{NUMBER}), "
    rf"t\((?P<df>{NUMBER})\) = (?P<t>{NUMBER}), p (?P<rel>[<=]) (?P<p>{NUMBER}) \((?P<adj>\w+)\)$",
    re.M,
)


def _close(printed: str, value: float, decimals: int) -> bool:
    """A number printed at ``decimals`` is ``value`` rounded (half a unit of the last digit)."""
    return abs(float(printed) - value) <= 0.5 * 10**-decimals + 1e-9


def _decimals(printed: str) -> int:
    return len(printed.partition(".")[2])


def check_tests(text: str, result: dict) -> None:
    """Every ANOVA row's F, df, p and η²G appear in the Results, in the report's order."""
    results = text.partition("# Results")[2].replace("*", "")
    pillai = [line for line in results.splitlines() if "Pillai = " in line]
    check_multivariate(pillai, result)
    tests = "\n".join(line for line in results.splitlines() if line not in pillai)
    printed = [m.groupdict() for m in TEST.finditer(tests)]
    assert len(printed) == len(result["anova"]), (printed, result["anova"])
    for row, shown in zip(result["anova"], printed, strict=True):
        corrected = row.get("eps_gg") is not None and row["eps_gg"] < 1
        scale = min(1.0, row["eps_gg"]) if corrected else 1.0
        p = row["p_gg"] if corrected else row["p"]
        assert _close(shown["df1"], row["df1"] * scale, _decimals(shown["df1"])), (row, shown)
        assert _close(shown["df2"], row["df2"] * scale, _decimals(shown["df2"])), (row, shown)
        assert _close(shown["F"], row["F"], 2), (row, shown)
        if shown["rel"] == "<":
            assert shown["p"] == ".001" and p < 0.001
        else:
            assert _close(shown["p"], p, 3), (row, shown)
        if row.get("ges") is not None and result["meta"]["model"] != "mixed":
            assert _close(shown["ges"], row["ges"], 2), (row, shown)
        name = row["effect"].split(":")
        assert (" × ".join(name) if len(name) > 1 else f"main effect of {name[0]}") in results


PILLAI = re.compile(
    rf"^- (?P<effect>.+?): Pillai = (?P<V>{NUMBER}), F\((?P<df1>{NUMBER}), (?P<df2>{NUMBER})\) = "
    rf"(?P<F>{NUMBER}), p (?P<rel>[<=]) (?P<p>{NUMBER})$"
)


def check_multivariate(lines: list[str], result: dict) -> None:
    """Pillai's trace of each within effect with more than one df, as the report has it."""
    rows = {
        r["effect"]: r
        for r in result["multivariate"]
        if r["test"] == "Pillai" and (r["df1"] or 0) > 1
    }
    assert len(lines) == len(rows)
    for line in lines:
        shown = PILLAI.match(line)
        assert shown is not None, line
        row = rows[shown["effect"].replace(" × ", ":")]
        assert _close(shown["V"], row["statistic"], 2) and _close(shown["F"], row["F"], 2)
        assert (float(shown["df1"]), float(shown["df2"])) == (row["df1"], row["df2"])
        if shown["rel"] == "<":
            assert row["p"] < 0.001
        else:
            assert _close(shown["p"], row["p"], 3)


def check_report_lines(text: str, result: dict) -> None:
    """Each test as the report's text prints it (after "effect: ", before its note) is in
    the Results as it is."""
    report = to_text(result)
    results = text.partition("# Results")[2].replace("*", "")
    for row in result["anova"]:
        line = next(line for line in report.splitlines() if line.startswith(row["effect"] + ": "))
        assert line.split(": ", 1)[1].split(" (")[0] in results, line
    for row in result["posthoc"]:
        assert f"- {apa.posthoc_line(row)}" in results.splitlines()


def check_comparisons(text: str, result: dict) -> None:
    """Every post hoc and planned contrast, each number at its printed rounding."""
    printed = [m.groupdict() for m in COMPARISON.finditer(text.replace("*", ""))]
    rows = result["posthoc"] + (result.get("contrasts") or [])
    assert len(printed) == len(rows)
    for row, shown in zip(rows, printed, strict=True):
        assert shown["contrast"].startswith(row["contrast"])
        assert _close(shown["estimate"], row["estimate"], 2)
        assert _close(shown["t"], row["t"], 2)
        assert _close(shown["df"], row["df"], _decimals(shown["df"]))
        if shown["rel"] == "<":
            assert row["p_adj"] < 0.001
        else:
            assert _close(shown["p"], row["p_adj"], 3)
        assert shown["adj"] == row["adjust"]


def check_means(text: str, result: dict, design: Design) -> None:
    factors = {f.name for f in design.factors}
    rows = {
        (r["effect"], str(r[r["effect"]])): r
        for r in result["descriptives"]
        if r["effect"] in factors
    }
    table = re.findall(rf"^\| (\w+) \| (\S+) \| ({NUMBER}) \| ({NUMBER}) \| (\d+) \|$", text, re.M)
    assert len(table) == len(rows)
    for effect, level, mean, sd, n in table:
        row = rows[(effect, level)]
        assert _close(mean, row["mean"], 2) and _close(sd, row["sd"], 2)
        assert int(n) == row["n"]


def check_participants(text: str, result: dict, count: int) -> None:
    people = text.partition("## Participants")[2].partition("## Stimuli")[0]
    assert f"{count + 1} people started the study" in people
    assert f"{count} completed it" in people
    assert "session not completed (*n* = 1)" in people
    analysed_n = result["meta"]["n_participants"]
    assert f"The analysis includes {analysed_n} participants" in people


@pytest.fixture
def url(sqlite_url):
    return sqlite_url


def test_the_demo_s_method_and_results_carry_the_report_s_numbers(url):
    design = store_study(url, "demo")
    text, result, facts = _text_and_result(url, "demo")
    check_tests(text, result)
    check_comparisons(text, result)
    check_means(text, result, design)
    check_participants(text, result, design.target_participants)
    check_report_lines(text, result)
    # what was run: the scale's anchors, the clips, self-initiation, no breaks, the plan
    assert "7-point scale (1 = very unnatural, 4 = neutral, 7 = very natural)" in text
    assert "18 clips" in text and "3 clips per combination" in text
    assert "participants started it themselves (Space or a tap)" in text
    assert "No breaks were scheduled" in text
    assert "with Bonferroni's correction" in text
    assert "profile: model vs others (weights 2, −1, −1)" in text
    assert "not preregistered" in text
    assert "Each of the 6 cells of the analysis held 10 participants' means, of 3 trials" in text
    assert "The median session lasted 12.0 min (10 completed sessions)" in text
    assert facts.recruited == 11


def test_the_formats_mark_up_the_same_text(url):
    store_study(url, "demo")
    with make_sessionmaker(make_engine(url))() as session:
        md = methods_text(session, "demo", "md")
        tex = methods_text(session, "demo", "tex")
        docx = methods_text(session, "demo", "docx-md")
        with pytest.raises(ValueError, match="--format"):
            methods_text(session, "demo", "rtf")
    assert md.startswith("# How natural is this blink?\n\n# Method\n\n## Participants")
    assert "\\section{Method}" in tex and "\\subsection{Participants}" in tex
    assert "\\textit{F}(" in tex and "$\\eta^2_G$" in tex and "\\begin{tabular}" in tex
    assert "#" not in tex.replace("\\#", "")  # escaped where it is text
    assert docx.startswith('---\ntitle: "How natural is this blink?"\n---')
    assert "η^2^~G~" in docx and "Table: Means" in docx and "{.mark}" in docx
    assert "> **Edit:**" in md


@pytest.mark.slow
@pytest.mark.parametrize(
    "name", ["smile-linearity-head", "smile-model-characters", "blink-profiles"]
)
def test_the_thesis_designs_method_and_results_carry_the_report_s_numbers(url, name):
    design = store_study(url, name)
    text, result, _ = _text_and_result(url, name)
    check_tests(text, result)
    check_comparisons(text, result)
    check_means(text, result, design)
    check_participants(text, result, design.target_participants)
    check_report_lines(text, result)
    if name == "smile-linearity-head":
        assert "pooled participant × cell error term" in text
        assert "slider from 0 (not genuine) to 100 (genuine)" in text
        assert "with Tukey's method" in text and "simple effects" in text
        assert "on Amazon Mechanical Turk" in text
    if name == "smile-model-characters":
        assert "linear mixed model" in text and "Satterthwaite's" in text
        assert "SD: *n* = 60, KB: *n* = 59, CP: *n* = 59" in text
    if name == "blink-profiles":
        assert "13.64 cm wide" in text and "blocks by character" in text
        # Ch2 §2.3.2 reports the multivariate F: F(4, 39) for profile, F(3, 40) for duration
        assert "profile: Pillai = " in text and "F(4, 39)" in text.replace("*", "")
        assert "F(3, 40)" in text.replace("*", "")
        assert "shown 2 times" in text


def test_a_locked_plan_is_said_preregistered_and_followed(url):
    from perceptlab.server.planning.lock import lock

    store_study(url, "demo", participants=6)
    with make_sessionmaker(make_engine(url))() as session:
        entry = lock(session, "demo")
        text = methods_text(session, "demo")
    plan = text.partition("## Analysis plan")[2].partition("# Results")[0]
    assert f"preregistered (lock {entry.sha256[:12]}, " in plan
    assert "design version 1); the analysis reported here follows it." in plan
    assert "not preregistered" not in text


def _command(monkeypatch, url: str, *argv: str):
    """`perceptlab methods ARGV` as its module defines it, on the database at `url`."""
    import argparse

    from perceptlab.server.cli.methods import add_methods
    from perceptlab.server.config import get_settings

    monkeypatch.setenv("PERCEPTLAB_DATABASE_URL", url)
    get_settings.cache_clear()
    parser = argparse.ArgumentParser(prog="perceptlab methods")
    add_methods(parser)
    args = parser.parse_args(argv)
    try:
        return args.run(args)
    finally:
        get_settings.cache_clear()


def test_the_command_writes_the_text_and_names_what_is_missing(url, monkeypatch, capsys, tmp_path):
    with pytest.raises(ValueError, match="no experiment 'demo'"):
        _command(monkeypatch, url, "demo")
    store_study(url, "demo", participants=5)
    assert _command(monkeypatch, url, "demo", "--format", "tex") == 0
    out = capsys.readouterr()
    assert out.out.startswith("\\section{How natural is this blink?}\n\n\\section{Method}")
    target = tmp_path / "methods.md"
    assert _command(monkeypatch, url, "demo", "-o", str(target)) == 0
    assert f"wrote {target}" in capsys.readouterr().err
    assert "The analysis includes 5 participants" in target.read_text(encoding="utf-8")


def test_a_design_without_an_analysis_section_is_refused_by_name(url, tmp_path):
    import shutil

    import yaml

    raw = yaml.safe_load((EXPERIMENTS / "demo.yaml").read_text())
    del raw["analysis"]
    (tmp_path / "demo.yaml").write_text(yaml.safe_dump(raw))
    shutil.copy(EXPERIMENTS / "demo.csv", tmp_path / "demo.csv")
    store_study(url, "demo", participants=3, folder=tmp_path)
    with make_sessionmaker(make_engine(url))() as session:
        with pytest.raises(ValueError, match="'demo' declares no analysis: section"):
            methods_text(session, "demo")
