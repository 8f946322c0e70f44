"""`analysis: {contrasts, random}` checked against the design's factors when it is loaded
(`perceptlab validate`, `perceptlab lock`), located as FILE:LINE:COLUMN, not at analysis time."""

from __future__ import annotations

import textwrap
from pathlib import Path

import pytest
from perceptlab.server.cli import main
from perceptlab.server.design.loading import DesignError, load_design

DESIGN = textwrap.dedent(
    """\
    slug: tiny
    title: Tiny
    scale: {type: likert, points: 7}
    factors:
      - {name: smile, levels: [model, linear, real]}
      - {name: head, levels: ["no", "yes"]}
      - {name: group, levels: [g1, g2], type: between}
    stimuli:
      - {id: a, file: a.mp4, levels: {smile: model, head: "no", group: g1}}
      - {id: b, file: b.mp4, levels: {smile: linear, head: "no", group: g1}}
      - {id: c, file: c.mp4, levels: {smile: real, head: "no", group: g1}}
      - {id: d, file: d.mp4, levels: {smile: model, head: "yes", group: g2}}
      - {id: e, file: e.mp4, levels: {smile: linear, head: "yes", group: g2}}
      - {id: f, file: f.mp4, levels: {smile: real, head: "yes", group: g2}}
    analysis:
      within: [smile]
      between: [group]
      model: mixed
      random: [participant]
      contrasts: ["smile=poly"]
    """
)
LINE = {"random": 19, "contrasts": 20}  # the lines of `random:` and `contrasts:` above


def problems_of(text: str, tmp_path: Path) -> list[str]:
    path = tmp_path / "d.yaml"
    path.write_text(text)
    with pytest.raises(DesignError) as caught:
        load_design(path, check_files=False)
    return [str(problem) for problem in caught.value.problems]


def with_list(key: str, items: str) -> str:
    old = {"random": "random: [participant]", "contrasts": 'contrasts: ["smile=poly"]'}[key]
    return DESIGN.replace(old, f"{key}: {items}")


def test_the_design_loads(tmp_path):
    path = tmp_path / "d.yaml"
    path.write_text(with_list("random", '[participant, "1+smile|participant", stimulus]'))
    analysis = load_design(path, check_files=False).design.analysis
    assert analysis is not None and analysis.contrasts == ["smile=poly"]


@pytest.mark.parametrize(
    ("items", "column", "message"),
    [
        ('["nosuch=poly"]', 15, "analysis.contrasts: 'nosuch=poly': no factor named 'nosuch'"),
        (
            '["smile=poly", "smile|head=poly"]',
            29,
            "analysis.contrasts: 'smile|head=poly': 'head' is not one of the analysis's "
            "factors (within, between)",
        ),
        (
            '["smile=model vs linear:1,-1"]',
            15,
            "analysis.contrasts: 'smile=model vs linear:1,-1': 'model vs linear' has 2 weights, "
            "not 3 (one per level of smile, in the design's order)",
        ),
        (
            '["smile:group=a:1,0,0,-1,0,0; b:1,-1"]',
            15,
            "analysis.contrasts: 'smile:group=a:1,0,0,-1,0,0; b:1,-1': 'b' has 2 weights, not 6 "
            "(one per level of smile:group, in the design's order)",
        ),
        (
            '["smile=poly3"]',
            15,
            "analysis.contrasts: 'smile=poly3': a polynomial of 3 levels has degree 1 to 2",
        ),
    ],
)
def test_a_contrast_naming_what_the_analysis_lacks_is_located(tmp_path, items, column, message):
    [problem] = problems_of(with_list("contrasts", items), tmp_path)
    assert problem == f"{tmp_path / 'd.yaml'}:{LINE['contrasts']}:{column}: {message}"


def test_a_malformed_contrast_is_the_parsers_message(tmp_path):
    [problem] = problems_of(with_list("contrasts", '["smile=a:1,one,-1"]'), tmp_path)
    assert problem == (
        f"{tmp_path / 'd.yaml'}:20:15: analysis.contrasts.0: contrast 'smile=a:1,one,-1': "
        "weight 'one' is not a number"
    )


@pytest.mark.parametrize(
    ("items", "column", "message"),
    [
        (
            '[participant, "smile | nobody"]',
            25,
            "analysis.random: 'smile | nobody': no column 'nobody' to group by (participant, "
            "stimulus, smile, head, group)",
        ),
        (
            '["1+hed|participant"]',
            12,
            "analysis.random: '1+hed|participant': slope: no factor named 'hed'",
        ),
        (
            '["head | participant"]',
            12,
            "analysis.random: 'head | participant': slope: 'head' is not one of the "
            "analysis's factors (within, between)",
        ),
    ],
)
def test_a_random_term_naming_unknown_columns_is_located(tmp_path, items, column, message):
    [problem] = problems_of(with_list("random", items), tmp_path)
    assert problem == f"{tmp_path / 'd.yaml'}:{LINE['random']}:{column}: {message}"


def test_a_malformed_random_term_is_the_parsers_message(tmp_path):
    [problem] = problems_of(with_list("random", '["0 + smile | participant"]'), tmp_path)
    assert problem.startswith(f"{tmp_path / 'd.yaml'}:19:12: analysis.random.0: random term ")
    assert problem.endswith("a term without its intercept is not offered")


def test_validate_prints_file_line_column(tmp_path, capsys):
    path = tmp_path / "d.yaml"
    path.write_text(with_list("contrasts", '["nosuch=poly"]'))
    assert main(["validate", "--no-files", str(path)]) == 1
    err = capsys.readouterr().err
    assert f"{path}:20:15: analysis.contrasts: 'nosuch=poly': no factor named 'nosuch'" in err
