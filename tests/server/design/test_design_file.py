"""Design files: every problem located as FILE:LINE:COLUMN, never a traceback."""

from __future__ import annotations

import string
import textwrap
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from perceptlab.server.design.loading import DesignError, load_design, parse_design

GOOD = textwrap.dedent(
    """\
    slug: tiny
    title: Tiny
    scale:
      type: likert
      points: 7
    factors:
      - name: profile
        levels: [model, linear]
    stimuli:
      - {id: a, file: a.mp4, levels: {profile: model}}
      - {id: b, file: b.mp4, levels: {profile: linear}}
    """
)


def problems_of(text: str, tmp_path: Path, name: str = "d.yaml", check_files: bool = False):
    path = tmp_path / name
    path.write_text(text)
    with pytest.raises(DesignError) as caught:
        load_design(path, check_files=check_files)
    return [str(problem) for problem in caught.value.problems]


def test_a_good_design_loads(tmp_path):
    path = tmp_path / "d.yaml"
    path.write_text(GOOD)
    loaded = load_design(path, check_files=False)
    assert [s.id for s in loaded.design.stimuli] == ["a", "b"]
    assert loaded.clip_dir == (tmp_path / "../stimuli/clips/tiny").resolve()


def test_a_yaml_syntax_error_names_file_line_and_column(tmp_path):
    broken = GOOD.replace("  points: 7", "  points: [7")
    [problem] = problems_of(broken, tmp_path)
    assert problem == (
        f"{tmp_path / 'd.yaml'}:6:8: YAML syntax: while parsing a flow sequence "
        "(started at line 5, column 11), expected ',' or ']', but got ':'"
    )


def test_an_unknown_key_points_at_the_key(tmp_path):
    [problem] = problems_of(GOOD.replace("  points: 7", "  points: 7\n  pionts: 5"), tmp_path)
    assert problem.endswith("d.yaml:6:3: scale.pionts: unknown key")


def test_a_wrong_type_points_at_the_value(tmp_path):
    [problem] = problems_of(GOOD.replace("points: 7", "points: seven"), tmp_path)
    assert ":5:11: scale.points: Input should be a valid integer" in problem


def test_a_missing_key_points_at_the_mapping_that_lacks_it(tmp_path):
    [problem] = problems_of(GOOD.replace("title: Tiny\n", ""), tmp_path)
    assert problem.endswith("d.yaml:1:1: title: required key is missing")


def test_an_undeclared_level_and_a_duplicate_key_are_located(tmp_path):
    problems = problems_of(GOOD.replace("profile: linear}", "profile: lineal}"), tmp_path)
    assert problems == [
        f"{tmp_path / 'd.yaml'}:11:44: stimulus 'b': level 'lineal' of factor 'profile' "
        "is not declared (model, linear)"
    ]
    [problem] = problems_of(GOOD.replace("title: Tiny", "title: Tiny\ntitle: Again"), tmp_path)
    assert problem.endswith("d.yaml:3:1: duplicate key 'title'")


def test_every_problem_is_reported_at_once(tmp_path):
    text = GOOD.replace("points: 7", "points: 70").replace("slug: tiny", "slug: Tiny Slug")
    problems = problems_of(text, tmp_path)
    assert any(":1:7: slug:" in p for p in problems)
    assert any(":5:11: scale.points:" in p for p in problems)


def test_missing_clips_are_reported_with_their_position(tmp_path):
    problems = problems_of(GOOD, tmp_path, check_files=True)
    assert len(problems) == 2
    assert ":10:19: stimulus 'a': clip file not found:" in problems[0]


def test_a_stimulus_csv_error_names_the_csv_line_and_column(tmp_path):
    (tmp_path / "s.csv").write_text("id,file,profile\na,a.mp4,model\nb,b.mp4,lineal\n")
    text = GOOD.split("stimuli:")[0] + "stimuli_file: s.csv\n"
    problems = problems_of(text, tmp_path)
    assert problems == [
        f"{tmp_path / 's.csv'}:3:3: stimulus 'b': level 'lineal' of factor 'profile' "
        "is not declared (model, linear)"
    ]
    (tmp_path / "s.csv").write_text("id,file,profil\na,a.mp4,model\n")
    assert problems_of(text, tmp_path)[0].endswith(
        "s.csv:1:3: column 'profil' is not id, file, a factor or make.<key>"
    )


def test_blocks_must_name_a_declared_within_factor(tmp_path):
    [problem] = problems_of(GOOD + "blocks:\n  by: character\n", tmp_path)
    assert problem.endswith("d.yaml:13:7: blocks.by: no factor named 'character'")


def test_the_version_text_changes_when_only_the_stimulus_csv_changes(tmp_path):
    (tmp_path / "s.csv").write_text("id,file,profile\na,a.mp4,model\nb,b.mp4,linear\n")
    text = GOOD.split("stimuli:")[0] + "stimuli_file: s.csv\n"
    first = parse_design(text, tmp_path / "d.yaml", check_files=False)
    (tmp_path / "s.csv").write_text("id,file,profile\na,a.mp4,model\nc,c.mp4,linear\n")
    second = parse_design(text, tmp_path / "d.yaml", check_files=False)
    assert first.sha256 != second.sha256


@settings(
    max_examples=300, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(st.text(alphabet=string.printable + "éß\u00a0", max_size=300))
def test_any_text_gives_a_design_or_located_problems_never_a_traceback(tmp_path, text):
    try:
        parse_design(text, tmp_path / "fuzz.yaml", check_files=False)
    except DesignError as error:
        assert error.problems
        assert all(
            str(problem).startswith(f"{tmp_path / 'fuzz.yaml'}:") for problem in error.problems
        )


@settings(
    max_examples=200, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(st.data())
def test_mutating_a_good_design_never_raises_anything_but_design_error(tmp_path, data):
    lines = GOOD.splitlines()
    index = data.draw(st.integers(0, len(lines) - 1))
    replacement = data.draw(
        st.sampled_from(
            [
                "",
                "x",
                "  - 3",
                "points: -1",
                ": :",
                "levels: []",
                "type: slider",
                "{",
                "id: a",
                "   bad: [1, 2",
            ]
        )
    )
    lines[index] = replacement
    try:
        parse_design("\n".join(lines), tmp_path / "m.yaml", check_files=False)
    except DesignError as error:
        assert error.problems


SCALES = GOOD.replace(
    "scale:\n  type: likert\n  points: 7\n",
    "scales:\n"
    "  - {name: natural, type: likert, points: 7}\n"
    "  - {name: genuine, type: slider, min: 0, max: 100}\n",
)


def test_several_named_scales_load_and_each_problem_of_them_is_located(tmp_path):
    path = tmp_path / "d.yaml"
    path.write_text(SCALES + "analysis: {dv: genuine}\n")
    design = load_design(path, check_files=False).design
    assert [scale.name for scale in design.scales] == ["natural", "genuine"]
    assert design.scale is None and design.first_scale.type == "likert"
    [unnamed] = problems_of(SCALES.replace("name: genuine, ", ""), tmp_path)
    assert unnamed.endswith("d.yaml:5:5: scales.1.name: required key is missing"), unnamed
    [bad] = problems_of(SCALES.replace("max: 100", "max: -5"), tmp_path)
    assert bad.endswith("d.yaml:5:5: scales.1: max (-5) must be greater than min (0)"), bad
    [twice] = problems_of(SCALES.replace("name: genuine", "name: natural"), tmp_path)
    assert twice.endswith(
        "d.yaml:5:12: scales: the name 'natural' is already another scale's name"
    ), twice
    [factor] = problems_of(SCALES.replace("name: genuine", "name: profile"), tmp_path)
    assert factor.endswith("d.yaml:5:12: scales: the name 'profile' is already a factor's name")
    [dv] = problems_of(SCALES + "analysis: {dv: pleasant}\n", tmp_path)
    assert dv.endswith(
        "d.yaml:12:16: analysis.dv: 'pleasant' is none of response, rt_ms, natural, genuine"
    ), dv
    [both] = problems_of(SCALES + "scale: {type: likert}\n", tmp_path)
    assert both.endswith("d.yaml:1:1: design: give either 'scale' or 'scales', not both"), both
    [none] = problems_of(GOOD.replace("scale:\n  type: likert\n  points: 7\n", ""), tmp_path)
    assert none.endswith("the design needs 'scale' (one) or 'scales' (a list of named scales)")
    [one] = problems_of(
        SCALES.replace("  - {name: genuine, type: slider, min: 0, max: 100}\n", ""), tmp_path
    )
    assert "d.yaml:4:3: scales: " in one and "at least 2" in one, one
