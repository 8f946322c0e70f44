"""analyze()'s JSON contract, the text and HTML renderings and `perceptlab analyze`."""

import argparse
import html
import json
import re

import numpy as np
import pandas as pd
import pytest
from helpers.paths import TESTS
from perceptlab.analysis.report import apa
from perceptlab.analysis.report.html import to_html
from perceptlab.analysis.report.result import analyze
from perceptlab.analysis.report.text import headlines, to_text
from perceptlab.server.cli import analyze as cli

FIXTURES = TESTS / "fixtures" / "analysis"
CONTRACT = {  # issue 3, "The JSON keys are a stable contract"
    "anova": {
        "effect",
        "df1",
        "df2",
        "mse",
        "F",
        "p",
        "ges",
        "pes",
        "eps_gg",
        "eps_hf",
        "p_gg",
        "p_hf",
    },
    "sphericity": {"effect", "W", "p"},
    "multivariate": {"effect", "test", "statistic", "F", "df1", "df2", "p"},
    "posthoc": {"effect", "contrast", "estimate", "se", "df", "t", "p", "p_adj", "adjust"},
}


@pytest.fixture(scope="module")
def obk_result():
    data = pd.read_csv(FIXTURES / "obk.csv")
    return analyze(
        data,
        "value",
        "id",
        ["phase", "hour"],
        ["treatment", "gender"],
        posthoc=["treatment", "phase:hour"],
        adjust="holm",
        simple="phase",
    )


def test_json_contract_keys_and_no_nan(obk_result):
    text = json.dumps(obk_result, allow_nan=False)  # raises on NaN / inf
    back = json.loads(text)
    for key in ["anova", "sphericity", "multivariate", "posthoc", "descriptives", "excluded"]:
        assert isinstance(back[key], list), key
    for key, keys in CONTRACT.items():
        assert back[key], key
        for row in back[key]:
            assert keys <= set(row), (key, keys - set(row))
    assert set(back["anova"][0]) == CONTRACT["anova"]  # nothing renamed or dropped


def test_json_effect_names_and_nulls(obk_result):
    effects = [r["effect"] for r in obk_result["anova"]]
    assert "treatment:gender:phase:hour" in effects
    between = next(r for r in obk_result["anova"] if r["effect"] == "treatment")
    assert between["eps_gg"] is None and between["p_gg"] is None  # undefined -> null
    assert isinstance(between["df1"], int)


def test_json_values_are_the_anova_values(obk_result):
    ref = json.loads((FIXTURES / "obk.json").read_text())["anova"]  # afex / car
    mine = {r["effect"]: r for r in obk_result["anova"]}
    for row in ref:
        assert mine[row["effect"]]["F"] == pytest.approx(row["F"], rel=1e-6)
        assert mine[row["effect"]]["mse"] == pytest.approx(row["MSE"], rel=1e-6)


def test_exclusions_report_is_listed_with_dropped_participants():
    data = pd.read_csv(FIXTURES / "md_12_1.csv")
    data = data[~((data.id == 2) & (data.angle == "deg8"))]
    with pytest.warns(UserWarning, match="dropped 1"):
        res = analyze(
            data,
            "rt",
            "id",
            ["angle", "noise"],
            exclusions_report=[{"participant": 99, "reason": "failed attention check"}],
        )
    assert [e["participant"] for e in res["excluded"]] == [99, 2]
    assert res["meta"]["n_participants"] == 9


@pytest.mark.slow
def test_text_report_has_apa_lines(obk_result):
    text = to_text(obk_result)
    # the corrected test, named (afex prints 1.60, 15.99), in every headline
    assert "phase: F(1.60, 15.99) = 16.13, p < .001, η²G = .22 (Greenhouse-Geisser)" in text
    assert "Pairwise comparisons (estimated marginal means; multivariate error model)" in text
    page = to_html(obk_result)
    for line in headlines(obk_result):
        assert html.escape(line, quote=False) in page and line in text


@pytest.mark.slow
def test_html_report_links_its_stylesheet_when_served(obk_result):
    page = to_html(obk_result, stylesheet="/admin/report.css")
    assert '<link rel="stylesheet" href="/admin/report.css">' in page
    assert "<style" not in page and "style=" not in page  # nothing inline for the CSP to block


def test_apa_formatting():
    row = {
        "df1": 4,
        "df2": 39,
        "F": 11.523,
        "p": 0.0000042,
        "ges": 0.1234,
        "eps_gg": 0.5,
        "p_gg": 0.0004,
    }
    assert apa.anova_line(row) == "F(4, 39) = 11.52, p < .001, η²G = .12"
    assert apa.anova_line(row, "gg") == "F(2, 19.50) = 11.52, p < .001, η²G = .12"
    assert apa.fmt_p(0.0342) == "p = .034"
    assert apa.fmt_prop(-0.5) == "-.50"
    assert apa.fmt_p(None) == "p = n/a"


@pytest.mark.slow
def test_html_report_is_self_contained(obk_result):
    page = to_html(obk_result)
    assert page.startswith("<!doctype html>")
    assert not re.search(r"(src|href)=\"(?!data:)", page)  # nothing fetched from outside
    assert page.count("<svg") >= 5  # the figures, inline
    assert "F(1.60, 15.99) = 16.13, p &lt; .001, η²G = .22" in page
    assert "Holm-adjusted" in page  # the post-hoc note names the method used
    assert "Multivariate error model" in page  # and the error model
    assert "<style>" in page  # saved on its own, the page carries its style


def parse(argv):
    parser = argparse.ArgumentParser()
    cli.add_analyze(parser)
    return parser.parse_args(argv)


def test_cli_json_to_file(tmp_path, capsys):
    out = tmp_path / "res.json"
    code = cli.run_csv(
        parse(
            [
                "--data",
                str(FIXTURES / "md_12_1.csv"),
                "--dv",
                "rt",
                "--subject",
                "id",
                "--within",
                "angle,noise",
                "--posthoc",
                "angle",
                "--adjust",
                "tukey",
                "--format",
                "json",
                "-o",
                str(out),
            ]
        )
    )
    assert code == 0
    res = json.loads(out.read_text())
    assert [r["effect"] for r in res["anova"]] == ["angle", "noise", "angle:noise"]
    assert {r["adjust"] for r in res["posthoc"]} == {"tukey"}


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--within", "angle,tilt"], "`within` factor 'tilt' is not a column"),
        (["--within", "angle", "--dv", "latency"], "`dv` column 'latency'"),
        (["--within", "angle", "--posthoc", "noize"], "`effect` factor 'noize'"),
    ],
)
def test_cli_bad_names_give_one_line_error_and_code_2(argv, message, capsys):
    code = cli.run_csv(
        parse(["--data", str(FIXTURES / "md_12_1.csv"), "--dv", "rt", "--subject", "id", *argv])
    )
    err = capsys.readouterr().err
    assert code == 2
    assert message in err and "Traceback" not in err


def test_cli_missing_file(capsys, tmp_path):
    assert cli.run_csv(parse(["--data", str(tmp_path / "none.csv")])) == 2
    assert "not found" in capsys.readouterr().err


def test_run_on_frame_with_default_column_names(capsys):
    rng = np.random.default_rng(0)
    frame = pd.DataFrame(
        [(p, a, rng.normal()) for p in range(6) for a in ["x", "y"]],
        columns=["participant", "A", "response"],
    )
    args = argparse.Namespace(
        dv="response",
        subject="participant",
        within="A",
        between="",
        format="text",
        output=None,
        progress=False,
    )
    assert cli.run_on_frame(frame, args) == 0
    assert "A: F(1, 5) = " in capsys.readouterr().out


FIX = TESTS / "fixtures" / "analysis"


def test_cli_pooled_error_gives_the_thesis_df_with_rs_f(tmp_path):
    # `perceptlab analyze --error pooled` on 57 participants x 16 cells: F(1, 840) for every
    # effect, with the F of R's summary(aov(y ~ space*time*smile*character + Error(id)))
    out = tmp_path / "res.json"
    argv = ["--data", str(FIX / "linearity57.csv"), "--within", "space,time,smile,character"]
    code = cli.run_csv(parse(argv + ["--error", "pooled", "--format", "json", "-o", str(out)]))
    assert code == 0
    res = json.loads(out.read_text())
    ref = {r["effect"]: r for r in json.loads((FIX / "linearity57.json").read_text())["pooled"]}
    assert {(r["df1"], r["df2"]) for r in res["anova"]} == {(1, 840)}
    for row in res["anova"]:
        assert row["F"] == pytest.approx(ref[row["effect"]]["F"], rel=1e-6)
    # 61 x 8: F(3, 420) and F(1, 420)
    code = cli.run_csv(
        parse(
            ["--data", str(FIX / "smile61.csv"), "--within", "smile,head", "--error", "pooled"]
            + ["--posthoc", "smile", "--adjust", "tukey", "--format", "json", "-o", str(out)]
        )
    )
    res = json.loads(out.read_text())
    ref = {r["effect"]: r for r in json.loads((FIX / "smile61.json").read_text())["pooled"]}
    anova = {r["effect"]: r for r in res["anova"]}
    assert (anova["smile"]["df1"], anova["smile"]["df2"]) == (3, 420)
    assert (anova["head"]["df1"], anova["head"]["df2"]) == (1, 420)
    for effect, row in anova.items():
        assert row["F"] == pytest.approx(ref[effect]["F"], rel=1e-6)
    assert {r["model"] for r in res["posthoc"]} == {"pooled"}


def test_flags_default_to_not_given_so_they_override_a_design():
    from perceptlab.server.design.schema import Analysis
    from perceptlab.server.planning.analysis_plan import analysis_call

    plan = Analysis(dv="rt_ms", within=["A"], adjust="holm", posthoc=["A"])
    assert analysis_call(plan, cli.given_options(parse([]))) == analysis_call(plan)
    call = analysis_call(
        plan, cli.given_options(parse(["--adjust", "bonferroni", "--dv", "response"]))
    )
    assert (call["adjust"], call["dv"], call["posthoc"]) == ("bonferroni", "response", ["A"])
    call = analysis_call(Analysis(within=["A"], model="mixed", random=["participant", "stimulus"]))
    assert call["random"] == ["participant", "stimulus"]


def test_help_documents_the_models_and_imports_no_science_stack():
    import subprocess
    import sys

    code = (
        "import sys, argparse\n"
        "from perceptlab.server.cli import analyze as cli\n"
        "p = argparse.ArgumentParser(); cli.add_analyze(p); text = p.format_help()\n"
        "heavy = [m for m in ('pandas', 'scipy', 'statsmodels', 'matplotlib')"
        " if m in sys.modules]\n"
        "print(heavy); print(text)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.startswith("[]")
    for word in ("multivariate", "univariate", "mixed", "--error pooled", "Satterthwaite", "sidak"):
        assert word in out.stdout
    for word in ("--contrast ", "--contrast-adjust", "duration=poly", "equally spaced", "--ddf"):
        assert word in out.stdout
