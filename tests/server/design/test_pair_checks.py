"""The design checks of choice designs' pairs: each problem said with its YAML line and column."""

from __future__ import annotations

import textwrap
from pathlib import Path

import pytest
from perceptlab.server.design.loading import DesignError, load_design

GOOD = textwrap.dedent(
    """\
    slug: pairs
    title: Pairs
    trial: choice
    pairs:
      compare: profile
    factors:
      - name: profile
        levels: [model, SL, AL]
      - name: duration
        levels: ["9", "13"]
    stimuli:
      - {id: model-9, file: model-9.mp4, levels: {profile: model, duration: "9"}}
      - {id: SL-9, file: SL-9.mp4, levels: {profile: SL, duration: "9"}}
      - {id: AL-9, file: AL-9.mp4, levels: {profile: AL, duration: "9"}}
      - {id: model-13, file: model-13.mp4, levels: {profile: model, duration: "13"}}
      - {id: SL-13, file: SL-13.mp4, levels: {profile: SL, duration: "13"}}
      - {id: AL-13, file: AL-13.mp4, levels: {profile: AL, duration: "13"}}
    practice:
      stimuli:
        - {id: p1, file: p1.mp4}
        - {id: p2, file: p2.mp4}
      pairs: [[p1, p2]]
    """
)


def problems_of(text: str, tmp_path: Path) -> list[str]:
    path = tmp_path / "d.yaml"
    path.write_text(text)
    with pytest.raises(DesignError) as caught:
        load_design(path, check_files=False)
    return [str(problem).removeprefix(f"{path}:") for problem in caught.value.problems]


def test_a_good_choice_design_loads(tmp_path):
    path = tmp_path / "d.yaml"
    path.write_text(GOOD)
    assert load_design(path, check_files=False).design.pairs.compare == "profile"


def test_compare_must_name_a_factor(tmp_path):
    [problem] = problems_of(GOOD.replace("compare: profile", "compare: profil"), tmp_path)
    assert problem == "5:12: pairs.compare: no factor named 'profil'"


def test_compare_must_not_be_a_between_factor(tmp_path):
    text = GOOD.replace("levels: [model, SL, AL]", "levels: [model, SL, AL]\n    type: between")
    problems = problems_of(text, tmp_path)
    assert "5:12: pairs.compare: 'profile' is a between factor: a participant sees one level" in (
        problems
    )


def test_every_level_needs_as_many_stimuli_in_each_cell_which_is_named(tmp_path):
    text = GOOD.replace(
        '  - {id: AL-13, file: AL-13.mp4, levels: {profile: AL, duration: "13"}}\n', ""
    )
    [problem] = problems_of(text, tmp_path)
    assert problem == (
        "5:12: pairs.compare: in duration=13 the levels of 'profile' have different numbers of "
        "stimuli (model: 1, SL: 1, AL: 0); each level needs as many"
    )


def test_listed_ids_must_be_stimuli(tmp_path):
    text = GOOD.replace("compare: profile", "list: [[model-9, SL-9], [model-13, XL-13]]")
    [problem] = problems_of(text, tmp_path)
    assert problem == "5:38: pairs.list: no stimulus 'XL-13'"


def test_practice_pairs_must_be_practice_stimuli(tmp_path):
    [problem] = problems_of(GOOD.replace("pairs: [[p1, p2]]", "pairs: [[p1, SL-9]]"), tmp_path)
    assert problem == "22:16: practice.pairs: 'SL-9' is no practice stimulus"


def test_practice_stimuli_of_a_choice_design_need_practice_pairs(tmp_path):
    [problem] = problems_of(GOOD.replace("  pairs: [[p1, p2]]\n", ""), tmp_path)
    assert problem.startswith("20:5: practice: the practice stimuli of a choice design")


def test_no_pairs_made_is_said(tmp_path):
    # adaptive procedures alone need no stimuli; pairs over none make no trial
    adaptive = textwrap.dedent(
        """\
        slug: pairs
        title: Pairs
        trial: choice
        pairs: {compare: profile}
        factors:
          - {name: profile, levels: [model, SL]}
        adaptive:
          procedures:
            - name: p
              method: staircase
              parameter: duration_frames
              grid: {from: 7, to: 13, step: 1}
              alternatives:
                - {name: shorter, offset: -1, make: {model: blink}}
                - {name: longer, offset: 1, make: {model: blink}}
              yes_when: shorter
              start: 10
              steps: [1]
              stop: {trials: 10}
        """
    )
    [problem] = problems_of(adaptive, tmp_path)
    assert (
        problem
        == "4:8: pairs: the design makes no pairs (no two stimuli differ in 'profile' alone)"
    )


def test_catch_trials_are_refused_in_choice_designs(tmp_path):
    text = GOOD + "catch_trials:\n  - {id: c, file: c.mp4, answer: 1}\n"
    [problem] = problems_of(text, tmp_path)
    assert problem.startswith("24:3: catch trials are not part of choice designs")


def test_blocks_by_the_compared_factor_is_refused(tmp_path):
    [problem] = problems_of(GOOD + "blocks: {by: profile}\n", tmp_path)
    assert problem.startswith("23:14: blocks.by: the two stimuli of pair 'model-9~SL-9' differ")


def test_blocks_lists_do_not_apply_to_pairs(tmp_path):
    problems = problems_of(GOOD + "blocks: {lists: {one: [model-9]}}\n", tmp_path)
    assert any("blocks.lists does not apply to pairs" in problem for problem in problems)


def test_a_listed_pair_across_between_groups_is_refused(tmp_path):
    text = GOOD.replace('levels: ["9", "13"]', 'levels: ["9", "13"]\n    type: between').replace(
        "compare: profile", "list: [[model-9, SL-13], [model-9, SL-9], [model-13, SL-13]]"
    )
    [problem] = problems_of(text, tmp_path)
    assert problem.startswith("5:10: pairs.list: 'model-9' and 'SL-13' differ in the between")


def test_practice_pairs_in_a_rating_design_are_refused(tmp_path):
    text = GOOD.replace("trial: choice\npairs:\n  compare: profile\n", "scale: {type: likert}\n")
    [problem] = problems_of(text, tmp_path)
    assert problem == "20:10: practice.pairs belongs to choice trials: add 'trial: choice'"


def test_a_factor_named_as_a_choice_column_is_refused(tmp_path):
    text = GOOD.replace("- name: duration", "- name: order").replace('duration: "', 'order: "')
    [problem] = problems_of(text, tmp_path)
    assert problem == "9:11: factor 'order': the name is an export column of choice trials"
