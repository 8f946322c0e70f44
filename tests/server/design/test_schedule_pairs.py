"""The scheduler of choice designs: pairs from `compare` or `list`, both orders, blocks, seeds."""

from __future__ import annotations

import subprocess
import sys
from collections import Counter

import pytest
from helpers.paths import ROOT
from hypothesis import given, settings
from hypothesis import strategies as st
from perceptlab.server.design.loading import load_design
from perceptlab.server.design.pairs import design_pairs, practice_count
from perceptlab.server.design.schedule import clip_files, schedule
from perceptlab.server.design.schema import Design

PROFILES = ["model", "SL", "AL"]
DURATIONS = ["9", "13"]


def choice_design(*, exemplars: int = 2, pairs: dict | None = None, **extra) -> Design:
    """profile x duration x character (between), `exemplars` stimuli per cell."""
    stimuli = [
        {
            "id": f"{p}-{d}-{c}-{e}",
            "file": f"{p}-{d}-{c}-{e}.mp4",
            "levels": {"profile": p, "duration": d, "character": c},
        }
        for p in PROFILES
        for d in DURATIONS
        for c in ["photoreal", "cartoon"]
        for e in range(1, exemplars + 1)
    ]
    return Design.model_validate(
        {
            "slug": "pairs",
            "title": "pairs",
            "trial": "choice",
            "pairs": pairs or {"compare": "profile"},
            "factors": [
                {"name": "profile", "levels": PROFILES},
                {"name": "duration", "levels": DURATIONS},
                {"name": "character", "levels": ["photoreal", "cartoon"], "type": "between"},
            ],
            "stimuli": stimuli,
            **extra,
        }
    )


PHOTOREAL = {"character": "photoreal"}


def main(design: Design, seed: int, between=PHOTOREAL):
    return [t for t in schedule(design, seed, between) if not t.practice]


def shown(trial) -> list[str]:
    """The stimulus ids in the order shown."""
    ids = [alternative["stimulus"] for alternative in trial.alternatives]
    return ids if trial.order == "ab" else ids[::-1]


def test_compare_pairs_every_two_levels_within_each_cell_kth_with_kth():
    pairs = design_pairs(choice_design())
    # 3 profile pairs x 2 durations x 2 characters x 2 exemplars
    assert len(pairs) == 3 * 2 * 2 * 2
    assert pairs[0].id == "model-9-photoreal-1~SL-9-photoreal-1"
    ids = {pair.id for pair in pairs}
    assert "SL-13-cartoon-2~AL-13-cartoon-2" in ids
    assert "model-13-cartoon-1~AL-13-cartoon-2" not in ids  # k-th with k-th only


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_counterbalance_shows_each_pair_once_in_each_order(seed):
    trials = main(choice_design(), seed)
    assert len(trials) == 12 * 2  # the photoreal group's 12 pairs, twice
    counts = Counter((t.stimulus, t.order) for t in trials)
    assert set(counts.values()) == {1}
    assert {order for _, order in counts} == {"ab", "ba"}
    assert Counter(t.stimulus for t in trials) == dict.fromkeys({t.stimulus for t in trials}, 2)


def test_repetitions_repeat_each_order():
    trials = main(choice_design(pairs={"compare": "profile", "repetitions": 3}), 4)
    assert set(Counter((t.stimulus, t.order) for t in trials).values()) == {3}


@pytest.mark.parametrize("seed", range(5))
def test_every_pair_differs_in_the_compared_factor_only_and_shares_the_others(seed):
    for trial in main(choice_design(), seed):
        a, b = (s.split("-") for s in shown(trial))
        assert a[0] != b[0] and a[1:3] == b[1:3] and a[3] == b[3]
        assert trial.levels == {"duration": a[1], "character": "photoreal"}
        assert "profile" not in trial.levels


def test_the_alternatives_are_in_design_order_with_their_files():
    trial = main(choice_design(), 7)[0]
    a, b = trial.alternatives
    assert PROFILES.index(a["name"].split("-")[0]) < PROFILES.index(b["name"].split("-")[0])
    assert a == {"name": a["stimulus"], "file": f"{a['stimulus']}.mp4", "stimulus": a["stimulus"],
                 "make": None}  # fmt: skip
    assert trial.stimulus == f"{a['stimulus']}~{b['stimulus']}"
    assert trial.to_dict()["alternatives"] == (a, b) and trial.to_dict()["order"] == trial.order
    files = {f"{s}": f"{s}.mp4" for s in (a["stimulus"], b["stimulus"])}
    assert clip_files(trial, files) == [f"{s}.mp4" for s in shown(trial)]


@settings(max_examples=50, deadline=None)
@given(st.integers(0, 2**31 - 1), st.booleans())
def test_the_same_seed_gives_the_same_session(seed, counterbalance):
    design = choice_design(pairs={"compare": "profile", "counterbalance": counterbalance})
    assert schedule(design, seed, PHOTOREAL) == schedule(design, seed, PHOTOREAL)


def test_different_seeds_give_different_orders():
    design = choice_design()
    orders = {tuple((t.stimulus, t.order) for t in main(design, seed)) for seed in range(30)}
    assert len(orders) == 30


@settings(max_examples=50, deadline=None)
@given(st.integers(0, 2**31 - 1))
def test_first_and_second_position_are_balanced_over_the_session(seed):
    trials = main(choice_design(), seed)
    first = Counter(shown(t)[0] for t in trials)
    second = Counter(shown(t)[1] for t in trials)
    assert first == second  # counterbalanced: each clip as often first as second
    by_level = Counter(shown(t)[0].split("-")[0] for t in trials)
    assert by_level == {"model": 8, "SL": 8, "AL": 8}


@settings(max_examples=50, deadline=None)
@given(st.integers(0, 2**31 - 1))
def test_one_order_per_pair_without_counterbalance_half_ab_half_ba(seed):
    design = choice_design(pairs={"compare": "profile", "counterbalance": False})
    trials = main(design, seed)
    assert len(trials) == 12 and len({t.stimulus for t in trials}) == 12
    assert Counter(t.order for t in trials) == {"ab": 6, "ba": 6}


def test_an_odd_number_of_pairs_leaves_either_order_one_more():
    ids = ["model-9-photoreal-1", "SL-9-photoreal-1", "AL-9-photoreal-1"]
    pairs = [[ids[0], ids[1]], [ids[0], ids[2]], [ids[1], ids[2]]]
    design = choice_design(pairs={"list": pairs, "counterbalance": False})
    counts = {
        tuple(sorted(Counter(t.order for t in main(design, seed)).values())) for seed in range(20)
    }
    assert counts == {(1, 2)}
    more = {Counter(t.order for t in main(design, seed)).most_common(1)[0][0] for seed in range(20)}
    assert more == {"ab", "ba"}


def test_without_counterbalance_the_order_of_a_pair_varies_across_seeds():
    design = choice_design(pairs={"compare": "profile", "counterbalance": False})
    pair = "model-9-photoreal-1~SL-9-photoreal-1"
    orders = {next(t.order for t in main(design, seed) if t.stimulus == pair) for seed in range(20)}
    assert orders == {"ab", "ba"}


def test_list_pairs_in_the_given_order_of_alternatives():
    design = choice_design(
        pairs={"list": [["SL-9-photoreal-1", "model-9-photoreal-1"]], "counterbalance": False},
    )
    [trial] = main(design, 3)
    assert [a["stimulus"] for a in trial.alternatives] == [
        "SL-9-photoreal-1",
        "model-9-photoreal-1",
    ]
    assert trial.levels == {"duration": "9", "character": "photoreal"}
    assert main(design, 3, {"character": "cartoon"}) == []


def test_blocks_by_a_shared_factor_keep_one_level_per_block():
    design = choice_design(blocks={"by": "duration", "order": "fixed", "repetitions": 2})
    trials = main(design, 11)
    assert [t.block for t in trials] == sorted(t.block for t in trials)
    assert sorted({t.block for t in trials}) == [1, 2, 3, 4]
    for block in (1, 2, 3, 4):
        [duration] = {t.levels["duration"] for t in trials if t.block == block}
        assert duration == DURATIONS[(block - 1) % 2]
    assert [t.index for t in trials] == list(range(len(trials)))


def test_practice_pairs_come_first_in_block_0():
    practice = {
        "stimuli": [{"id": "p1", "file": "p1.mp4"}, {"id": "p2", "file": "p2.mp4"},
                    {"id": "p3", "file": "p3.mp4"}],
        "pairs": [["p1", "p2"], ["p3", "p1"]],
    }  # fmt: skip
    design = choice_design(practice=practice)
    assert practice_count(design) == 2  # pairs, not the 3 stimuli
    trials = schedule(design, 5, PHOTOREAL)
    head = trials[:2]
    assert [t.stimulus for t in head] == ["p1~p2", "p3~p1"]
    assert all(t.practice and t.block == 0 for t in head)
    assert Counter(t.order for t in head) == {"ab": 1, "ba": 1}
    assert not any(t.practice for t in trials[2:])
    assert [t.index for t in trials] == list(range(len(trials)))


def test_a_long_pair_id_is_a_short_hash():
    design = Design.model_validate(
        {
            "slug": "long",
            "title": "long",
            "trial": "choice",
            "pairs": {"list": [["a" * 40, "b" * 40]]},
            "stimuli": [{"id": "a" * 40, "file": "a.mp4"}, {"id": "b" * 40, "file": "b.mp4"}],
        }
    )
    ids = {t.stimulus for t in schedule(design, 1)}
    assert len(ids) == 1 and all(len(i) <= 64 and i.startswith("pair-") for i in ids)


def test_rating_designs_keep_their_trials_plain():
    design = Design.model_validate(
        {
            "slug": "r",
            "title": "r",
            "scale": {"type": "likert"},
            "stimuli": [{"id": "s", "file": "s.mp4"}],
        }
    )
    [trial] = schedule(design, 1)
    assert trial.alternatives is None and trial.order is None
    assert clip_files(trial, {"s": "s.mp4"}) == ["s.mp4"]
    assert set(trial.to_dict()) == {"index", "block", "stimulus", "levels", "practice", "catch"}


@pytest.mark.slow
def test_the_2afc_example_validates_and_asks_every_two_profiles_in_40_trials():
    path = ROOT / "experiments" / "blink-profiles-2afc.yaml"
    result = subprocess.run(
        [sys.executable, "-m", "perceptlab", "validate", "--no-files", str(path)],
        capture_output=True,
        text=True,
        check=False,
        timeout=120,
    )
    assert result.returncode == 0, result.stderr
    design = load_design(path, check_files=False).design
    trials = schedule(design, 2026)
    practice, main = trials[:1], trials[1:]
    assert [t.stimulus for t in practice] == ["practice-model~practice-SL"]
    assert len(main) == 40 and len({t.stimulus for t in main}) == 40
    assert Counter(t.order for t in main) == {"ab": 20, "ba": 20}
    compared = Counter(
        tuple(sorted(a["stimulus"].rsplit("-", 2)[0] for a in t.alternatives)) for t in main
    )
    assert len(compared) == 10 and set(compared.values()) == {4}  # 2 durations x 2 exemplars
    for trial in main:
        a, b = (alternative["stimulus"].rsplit("-", 2) for alternative in trial.alternatives)
        assert a[0] != b[0] and a[1:] == b[1:]  # profile differs; duration, exemplar shared
