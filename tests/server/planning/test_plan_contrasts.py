"""Planned contrasts declared in a design's `analysis:` section: the plan reaches analyze()
(and a flag overrides it), and a malformed contrast is located as FILE:LINE:COLUMN."""

from __future__ import annotations

import json
import textwrap
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from helpers.paths import ROOT, TESTS
from perceptlab.analysis.report.result import analyze
from perceptlab.server.cli import analyze as cli
from perceptlab.server.design.loading import DesignError, load_design
from perceptlab.server.planning.analysis_plan import analysis_call

FIXTURES = TESTS / "fixtures" / "analysis"
REF = json.loads((FIXTURES / "contrasts.json").read_text())
DESIGN = textwrap.dedent(
    """\
    slug: dose
    title: Dose
    scale: {type: slider, min: 0, max: 20}
    factors:
      - {name: dose, levels: ["1", "2", "4", "8"]}
      - {name: group, levels: [g1, g2], type: between}
    stimuli:
      - {id: a, file: a.mp4, levels: {dose: "1", group: g1}}
      - {id: b, file: b.mp4, levels: {dose: "2", group: g1}}
      - {id: c, file: c.mp4, levels: {dose: "4", group: g1}}
      - {id: d, file: d.mp4, levels: {dose: "8", group: g1}}
      - {id: e, file: a.mp4, levels: {dose: "1", group: g2}}
      - {id: f, file: b.mp4, levels: {dose: "2", group: g2}}
      - {id: g, file: c.mp4, levels: {dose: "4", group: g2}}
      - {id: h, file: d.mp4, levels: {dose: "8", group: g2}}
    analysis:
      within: [dose]
      between: [group]
      model: univariate
      contrasts: ["dose=poly", "group=g2 - g1:-1,1"]
      contrast_adjust: holm
    """
)


def load(text: str, tmp_path: Path):
    path = tmp_path / "dose.yaml"
    path.write_text(text)
    return load_design(path, check_files=False).design


def dose_frame() -> pd.DataFrame:
    data = pd.read_csv(FIXTURES / "dose22.csv")
    data["dose"] = pd.Categorical(data.dose.astype(str), categories=["1", "2", "4", "8"])
    return data


def test_declared_contrasts_reach_the_analysis(tmp_path):
    design = load(DESIGN, tmp_path)
    call = analysis_call(design.analysis)
    assert call["contrasts"] == ["dose=poly", "group=g2 - g1:-1,1"]
    result = analyze(dose_frame(), **call)
    # contrast(emmeans(univariate_fit, ~dose, model = "univariate"), method = "poly",
    # adjust = "holm") in tests/r/make_contrast_fixtures.R
    ref = next(c for c in REF["cases"] if c["spec"] == "dose=poly" and c["model"] == "univariate")
    rows = [r for r in result["contrasts"] if r["effect"] == "dose"]
    assert [r["contrast"] for r in rows] == [r["contrast"] for r in ref["rows"]]
    for mine, r in zip(rows, ref["rows"], strict=True):
        assert (mine["model"], mine["adjust"]) == ("univariate", "holm")
        for key in ("estimate", "se", "df", "p_adj"):
            assert mine[key] == pytest.approx(r[key], rel=1e-6), key
    group = [r for r in result["contrasts"] if r["effect"] == "group"]
    assert [r["contrast"] for r in group] == ["g2 - g1"]
    # a flag replaces the declared contrasts and their adjustment
    given = cli.given_options(
        _parse(["--contrast", "dose=poly1", "--contrast-adjust", "bonferroni"])
    )
    call = analysis_call(design.analysis, given)
    assert (call["contrasts"], call["contrast_adjust"]) == (["dose=poly1"], "bonferroni")
    only = analyze(dose_frame(), **call)["contrasts"]
    assert [r["contrast"] for r in only] == ["linear"]
    assert only[0]["estimate"] == pytest.approx(rows[0]["estimate"], rel=1e-12)


def _parse(argv):
    import argparse

    parser = argparse.ArgumentParser()
    cli.add_analyze(parser)
    return parser.parse_args(argv)


def test_a_malformed_contrast_names_file_line_and_column(tmp_path):
    bad = DESIGN.replace('"group=g2 - g1:-1,1"', '"group=g2 - g1:-1,one"')
    with pytest.raises(DesignError) as caught:
        load(bad, tmp_path)
    [problem] = [str(p) for p in caught.value.problems]
    assert problem.startswith(f"{tmp_path / 'dose.yaml'}:20:")
    assert "contrast 'group=g2 - g1:-1,one': weight 'one' is not a number" in problem
    bad = DESIGN.replace("contrast_adjust: holm", "contrast_adjust: tukey")
    with pytest.raises(DesignError) as caught:
        load(bad, tmp_path)
    assert ":21:" in str(caught.value.problems[0])


def test_the_html_report_shows_the_contrasts_and_their_model():
    from perceptlab.analysis.report.html import to_html

    result = analyze(
        dose_frame(), within="dose", between="group", contrasts=["dose=poly"], model="univariate"
    )
    page = to_html(result)
    assert "<h2>Planned contrasts</h2>" in page and "quadratic" in page
    assert "Univariate error model" in page and "Not adjusted" in page
    assert np.isfinite([r["se"] for r in result["contrasts"]]).all()


def test_the_demo_designs_contrast_is_the_weighted_mean_difference():
    from perceptlab.server.planning.analysis_plan import in_design_order

    design = load_design(ROOT / "experiments" / "demo.yaml", check_files=False).design
    rng = np.random.default_rng(8)
    rows = [
        (p, prof, dur, rng.integers(1, 8))
        for p in range(9)
        for prof in ["ease", "linear", "model"]  # not the design's order: it must not matter
        for dur in ["13", "9"]
    ]
    frame = in_design_order(
        design, pd.DataFrame(rows, columns=["participant", "profile", "duration", "response"])
    )
    [row] = analyze(frame, **analysis_call(design.analysis))["contrasts"]
    assert row["contrast"] == "model vs others"
    means = frame.groupby("profile", observed=True).response.mean()
    # weights 2, -1, -1 on the design's levels model, linear, ease (cells weighted equally)
    expected = 2 * means["model"] - means["linear"] - means["ease"]
    assert row["estimate"] == pytest.approx(expected, rel=1e-12)
    # multivariate model, one within factor: the one-sample t of each participant's score
    wide = frame.groupby(["participant", "profile"], observed=True).response.mean().unstack()
    scores = 2 * wide["model"] - wide["linear"] - wide["ease"]
    assert row["t"] == pytest.approx(scores.mean() / (scores.std() / np.sqrt(9)), rel=1e-10)
    assert row["df"] == 8
