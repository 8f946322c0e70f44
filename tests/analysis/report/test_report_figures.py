"""The HTML report's figures (points and intervals on the scale's range, each participant's
means behind them), its numbers that are rounding errors of 0, its summary line and landmark."""

from __future__ import annotations

import copy
import re
import xml.etree.ElementTree as ET

import numpy as np
import pandas as pd
import pytest
from perceptlab.analysis.report.html import stylesheet_text, to_html
from perceptlab.analysis.report.plots import BOTTOM, HEIGHT, TOP
from perceptlab.analysis.report.result import analyze
from perceptlab.analysis.report.text import to_text

SVG = "{http://www.w3.org/2000/svg}"


def ratings(n: int = 4, spread: float = 2.5, seed: int = 3) -> pd.DataFrame:
    """A 7-point rating of a within factor `profile` by `n` participants in two groups, so
    varied that with few participants a 95 % interval reaches past the scale's ends."""
    rng = np.random.default_rng(seed)
    rows = [
        (p, "ab"[p % 2], level, int(np.clip(round(base + rng.normal(0, spread)), 1, 7)))
        for p in range(n)
        for level, base in (("AL", 1.5), ("SL", 4), ("model", 6.5))
        for _ in range(3)
    ]
    return pd.DataFrame(rows, columns=["participant", "group", "profile", "response"])


def figures_of(page: str) -> list[ET.Element]:
    return [ET.fromstring(svg) for svg in re.findall(r"<svg .*?</svg>", page, re.S)]


def y_ticks(svg: ET.Element) -> list[str]:
    (axis,) = [g for g in svg.iter(f"{SVG}g") if g.get("class") == "y-axis"]
    return [t.text or "" for t in axis.iter(f"{SVG}text")]


def dots(svg: ET.Element, kind: str) -> list[ET.Element]:
    (group,) = [g for g in svg.iter(f"{SVG}g") if g.get("class") == kind]
    return list(group)


@pytest.fixture(scope="module")
def few():
    data = ratings()
    return data, analyze(data, within="profile", between="group")


def test_the_axis_is_the_scales_range_though_an_interval_reaches_past_it(few):
    data, result = few
    (row,) = [
        r for r in result["descriptives"] if r["effect"] == "profile" and r["profile"] == "AL"
    ]
    assert row["emm"] - row["ci_cm"] < 1  # the interval itself runs past the scale's end
    page = to_html(result, data, scale_range=(1, 7))
    profile = figures_of(page)[1]  # group, profile, group:profile
    assert profile.find(f"{SVG}title").text == "response by profile"
    assert y_ticks(profile) == ["1", "2", "3", "4", "5", "6", "7"]
    assert profile.get("data-range") == "1 7"
    for line in dots(profile, "means"):  # nothing is drawn past the axis' ends
        for name in ("y1", "y2", "cy"):
            if line.get(name) is not None:
                assert TOP <= float(line.get(name)) <= HEIGHT - BOTTOM
    slider = to_html(result, data, scale_range=(0, 100))
    assert y_ticks(figures_of(slider)[1]) == ["0", "20", "40", "60", "80", "100"]


def test_without_a_scale_the_axis_spans_the_data(few):
    data, result = few
    ticks = [float(t) for t in y_ticks(figures_of(to_html(result, data))[1])]
    lows = [r["emm"] - r["ci_cm"] for r in result["descriptives"] if r["effect"] == "profile"]
    assert ticks[0] <= min(lows) and ticks[0] < 1  # rounded out to hold every interval


def test_each_participants_means_are_drawn_faintly_behind_the_means(few):
    data, result = few
    page = to_html(result, data, scale_range=(1, 7))
    group, profile, both = figures_of(page)
    assert len(dots(profile, "participants")) == 4 * 3  # four participants, three levels
    assert len(dots(group, "participants")) == 4
    assert len(dots(both, "participants")) == 4 * 3
    assert dots(profile, "participants")[0].get("r") == "2.5"
    assert [g.get("fill-opacity") for g in profile if g.get("class") == "participants"] == ["0.22"]
    assert "participants" not in [g.get("class") for g in figures_of(to_html(result))[1]]


def test_each_figure_names_its_interval(few):
    data, result = few
    page = to_html(result, data, scale_range=(1, 7))
    captions = re.findall(r"<figcaption>(.*?)</figcaption>", page)
    assert (
        captions[0]
        == "response by group: means and 95 % CI, between-participant (t with n - 1 df)."
    )
    assert "95 % CI, within-participant (Cousineau 2005 normalisation with Morey" in captions[1]
    desc = figures_of(page)[1].find(f"{SVG}desc").text or ""
    assert "axis 1 to 7" in desc and "profile AL: " in desc  # every mean, told in words


def test_tiny_numbers_print_as_zero(few):
    _, result = few
    result = copy.deepcopy(result)
    result["posthoc"] = [
        {
            "effect": "profile",
            "contrast": a,
            "estimate": value,
            "se": 0.4,
            "df": 3,
            "t": value / 0.4,
            "p": 1.0,
            "p_adj": 1.0,
            "adjust": "none",
            "model": "multivariate",
            "by": None,
            "ci_low": -1.2,
            "ci_high": 1.2,
        }
        for a, value in (("AL - SL", 4.44e-16), ("SL - model", -6.66e-16))
    ]
    result["meta"]["posthoc_model"] = "multivariate"
    text, page = to_text(result), to_html(result)
    for shown in (text, page):
        assert "e-16" not in shown and "-0.00" not in shown
    assert "AL - SL: Δ = 0.00, t(3) = 0.00" in text
    assert "SL - model: Δ = 0.00" in text
    assert "<td>AL - SL</td><td>0.0000</td>" in page


def test_summary_line_names_only_the_factors_there_are(few):
    data, result = few
    assert "within: profile; between: group" in to_text(result)
    within_only = analyze(data, within="profile")
    first_line = to_text(within_only).splitlines()[0]
    (summary,) = re.findall(r"<p class=\"note\">(Dependent variable .*?)</p>", to_html(within_only))
    assert first_line.endswith(
        "4 participants, trials averaged per participant x cell; within: profile"
    )
    assert summary.endswith(
        "4 participants, trials averaged per participant x cell; within: profile."
    )


def test_one_font_and_a_main_landmark(few):
    data, result = few
    page = to_html(result, data)
    assert page.count("<main>") == 1 and "</main></body>" in page
    assert "serif" not in stylesheet_text().replace("sans-serif", "")
    assert "font-family" not in "".join(re.findall(r"<svg .*?</svg>", page, re.S))


def test_the_command_takes_the_scales_range_for_a_csv(tmp_path, capsys):
    import argparse

    from perceptlab.server.cli import analyze as cli

    parser = argparse.ArgumentParser()
    cli.add_analyze(parser)
    csv = tmp_path / "ratings.csv"
    ratings().to_csv(csv, index=False)
    out = tmp_path / "report.html"
    argv = ["--data", str(csv), "--within", "profile", "--format", "html", "-o", str(out)]
    assert cli.run_csv(parser.parse_args([*argv, "--scale-range", "1", "7"])) == 0
    (figure,) = figures_of(out.read_text())
    assert figure.get("data-range") == "1 7"
    assert len(dots(figure, "participants")) == 4 * 3  # the CSV's participants, behind
    out.unlink()
    assert cli.run_csv(parser.parse_args([*argv, "--scale-range", "7", "1"])) == 2
    assert "--scale-range: LOW (7) must be below HIGH (1)" in capsys.readouterr().err
    assert not out.exists()  # a bad range writes nothing
