"""The scheduler: counts, blocks and determinism, on generated designs and the thesis's eight."""

from __future__ import annotations

from collections import Counter

import pytest
from helpers.paths import ROOT
from hypothesis import given, settings
from hypothesis import strategies as st
from perceptlab.server.design.loading import load_design
from perceptlab.server.design.schedule import between_cells, schedule
from perceptlab.server.design.schema import Design

EXPERIMENTS = ROOT / "experiments"


@st.composite
def designs(draw) -> Design:
    n_levels = draw(st.lists(st.integers(2, 4), min_size=1, max_size=3))
    factors = [
        {"name": f"f{i}", "levels": [f"l{j}" for j in range(n)]} for i, n in enumerate(n_levels)
    ]
    exemplars = draw(st.integers(1, 3))
    stimuli = []
    for number in range(draw(st.integers(1, 3)) * exemplars):
        levels = {f["name"]: draw(st.sampled_from(f["levels"])) for f in factors}
        stimuli.append({"id": f"s{number}", "file": f"s{number}.mp4", "levels": levels})
    by = draw(st.sampled_from([None, "f0"]))
    blocks = {
        "by": by,
        "order": draw(st.sampled_from(["random", "fixed", "alternate"])),
        "repetitions": draw(st.integers(1, 3)),
        "shuffle": draw(st.booleans()),
    }
    practice = [{"id": f"p{i}", "file": "p.mp4"} for i in range(draw(st.integers(0, 2)))]
    return Design.model_validate(
        {
            "slug": "generated",
            "title": "generated",
            "scale": {"type": "likert"},
            "factors": factors,
            "stimuli": stimuli,
            "blocks": blocks,
            "practice": {"stimuli": practice},
        }
    )


@settings(max_examples=200, deadline=None)
@given(designs(), st.integers(0, 2**31 - 1))
def test_every_stimulus_appears_as_often_as_the_design_says(design, seed):
    trials = schedule(design, seed)
    main = [t for t in trials if not t.practice]
    repetitions = design.blocks.repetitions
    assert Counter(t.stimulus for t in main) == {s.id: repetitions for s in design.stimuli}
    assert [t.index for t in trials] == list(range(len(trials)))
    assert [t.stimulus for t in trials if t.practice] == [s.id for s in design.practice.stimuli]
    assert all(t.block == 0 for t in trials if t.practice)
    blocks = [t.block for t in main]
    assert blocks == sorted(blocks)  # blocks are contiguous
    if design.blocks.by:
        for block in set(blocks):
            levels = {t.levels[design.blocks.by] for t in main if t.block == block}
            assert len(levels) == 1


@settings(max_examples=100, deadline=None)
@given(designs(), st.integers(0, 2**31 - 1))
def test_the_same_seed_gives_the_same_order(design, seed):
    assert schedule(design, seed) == schedule(design, seed)


def test_different_seeds_give_different_orders():
    design = load_design(EXPERIMENTS / "smile-model.yaml", check_files=False).design
    orders = {tuple(t.stimulus for t in schedule(design, seed)) for seed in range(50)}
    assert len(orders) == 50  # 24! orders: fifty seeds never collide in practice


def test_a_between_level_is_required_and_checked():
    design = load_design(EXPERIMENTS / "smile-model-characters.yaml", check_files=False).design
    with pytest.raises(ValueError, match="between: participant needs a level of 'character'"):
        schedule(design, 1)
    with pytest.raises(ValueError, match="needs a level"):
        schedule(design, 1, {"character": "XX"})


def load(name: str) -> Design:
    return load_design(EXPERIMENTS / f"{name}.yaml", check_files=False).design


def main_trials(design: Design, seed: int, between=None):
    return [t for t in schedule(design, seed, between) if not t.practice]


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_blink_profiles_400_trials_in_4_blocks_of_one_characters_100_clips_each_twice(seed):
    design = load("blink-profiles")
    trials = main_trials(design, seed)
    assert len(trials) == 400
    blocks = sorted({t.block for t in trials})
    assert blocks == [1, 2, 3, 4]
    characters = []
    for block in blocks:
        inside = [t for t in trials if t.block == block]
        assert len(inside) == 100 and len({t.stimulus for t in inside}) == 100
        [character] = {t.levels["character"] for t in inside}
        characters.append(character)
    assert characters[0] != characters[1] and characters[:2] == characters[2:]  # alternating
    assert set(Counter(t.stimulus for t in trials).values()) == {2}
    assert len({t.stimulus for t in trials}) == 200  # 5 profiles x 4 durations x 2 x 5 exemplars


def test_blink_profiles_first_block_is_random_across_participants():
    design = load("blink-profiles")
    first = {main_trials(design, seed)[0].levels["character"] for seed in range(20)}
    assert first == {"photoreal", "cartoon"}


def test_blink_closure_two_alternating_character_blocks_of_160():
    trials = main_trials(load("blink-closure"), 5)
    assert len(trials) == 320 and len({t.stimulus for t in trials}) == 320
    for block in (1, 2):
        inside = [t for t in trials if t.block == block]
        assert len(inside) == 160 and len({t.levels["character"] for t in inside}) == 1


def test_blink_lower_lid_two_random_blocks_of_all_80():
    trials = main_trials(load("blink-lower-lid"), 5)
    assert len(trials) == 160
    for block in (1, 2):
        inside = [t for t in trials if t.block == block]
        assert len({t.stimulus for t in inside}) == 80
        assert Counter(t.levels["lower_lid"] for t in inside) == dict.fromkeys(
            ["both", "vertical", "horizontal", "none"], 20
        )


@pytest.mark.parametrize(
    ("name", "trials", "stimuli"),
    [
        ("smile-video-pretest", 24, 12),
        ("smile-linearity-head", 48, 48),
        ("smile-linearity-nohead", 48, 48),
        ("smile-model", 24, 24),
    ],
)
def test_smile_designs_trial_counts(name, trials, stimuli):
    planned = main_trials(load(name), 11)
    assert len(planned) == trials and len({t.stimulus for t in planned}) == stimuli


def test_smile_model_characters_gives_each_participant_one_characters_24_clips():
    design = load("smile-model-characters")
    cells = between_cells(design)
    assert cells == [{"character": c} for c in ("SD", "KB", "CP")]
    for cell in cells:
        trials = main_trials(design, 3, cell)
        assert len(trials) == 24 and len({t.stimulus for t in trials}) == 24
        assert {t.levels["character"] for t in trials} == {cell["character"]}
        assert Counter(t.levels["smile_type"] for t in trials) == {"model": 12, "ease": 12}


def test_the_thesis_target_sample_sizes():
    # The participants of each experiment in Trutoiu (2014): Ch2 Exp1-3, Ch3 §3.2.3 and Exp1-2,
    # Ch4 Exp1-2 (the designs' `target_participants`).
    expected = {
        "blink-closure": 32,
        "blink-profiles": 43,
        "blink-lower-lid": 20,
        "smile-video-pretest": 30,
        "smile-linearity-head": 57,
        "smile-linearity-nohead": 61,
        "smile-model": 61,
        "smile-model-characters": 178,
    }
    assert {name: load(name).target_participants for name in expected} == expected
