"""Ch5 blink–smile timing: surrogates from shuffled inter-blink intervals, paired t-tests."""

from __future__ import annotations

import numpy as np
import pytest
from perceptlab.analysis.timing import (
    SmileEvents,
    blink_events,
    blink_smile_timing,
    cohens_d,
    event_distances,
    measured_and_expected,
    screen_participants,
    surrogate_blinks,
)
from perceptlab.stimuli.models.placement import place_blinks


def _participants(seed: int, coupled: bool, n: int = 22) -> list[SmileEvents]:
    """One minute at 30 fps around a smile per participant; optionally a blink just before
    the smile offset (the coupling Ch5 found) replacing the blinks of the 2 s before it."""
    rng = np.random.default_rng(seed)
    out = []
    for i in range(n):
        onset = int(rng.integers(800, 900))
        offset = onset + int(rng.integers(60, 100))
        times, x = [], rng.uniform(0, 60)
        while x < 1800:
            times.append(x)
            x += rng.gamma(4.0, 14.0)  # mean IBI 56 frames ≈ 32 blinks per minute
        blinks = np.round(np.array(times))
        if coupled:
            keep = (blinks < offset - 60) | (blinks > offset)
            blinks = np.sort(np.r_[blinks[keep], offset - rng.integers(3, 10)])
        out.append(SmileEvents(f"p{i}", blinks, float(onset), float(offset)))
    return out


def test_event_distances_and_surrogates_keep_the_intervals() -> None:
    assert event_distances(np.array([10, 50, 90]), 50) == (0.0, 40.0)
    b, a = event_distances(np.array([10]), 5)
    assert np.isnan(b) and a == 5.0
    blinks = np.array([5.0, 20, 60, 65, 130])
    sur = surrogate_blinks(blinks, np.random.default_rng(0), 200)
    assert sur.shape == (200, 5)
    assert np.all(sur[:, 0] == 5)
    assert all(sorted(np.diff(row)) == sorted(np.diff(blinks)) for row in sur)
    assert len({tuple(row) for row in sur}) > 10


def test_surrogate_test_finds_a_planted_offset_coupling() -> None:
    result = blink_smile_timing(_participants(0, coupled=True), n_surrogates=1000, seed=1)
    row = result.set_index("measure").loc["offset_before"]
    assert row["n"] == 22 and row["df"] == 21
    assert row["p"] < 0.001
    assert row["measured_mean"] > row["expected_mean"]  # closer to the offset (less negative)
    assert row["cohens_d"] > 0.8


@pytest.mark.slow
def test_surrogate_test_finds_nothing_in_uncoupled_data() -> None:
    ps = [
        blink_smile_timing(_participants(s, coupled=False), n_surrogates=300, seed=s)
        .set_index("measure")
        .loc["offset_before", "p"]
        for s in range(10)
    ]
    # Under the null p is uniform: a planted effect would make all of them tiny.
    assert np.median(ps) > 0.1 and sum(p < 0.05 for p in ps) <= 3


def test_cohens_d_pooled_sd() -> None:
    a, b = np.array([1.0, 2, 3, 4]), np.array([2.0, 3, 4, 5])
    assert cohens_d(a, b) == pytest.approx(-1 / np.std(a, ddof=1))


def test_blink_events_from_an_eyelid_signal() -> None:
    rng = np.random.default_rng(2)
    d = 10 + rng.normal(0, 0.2, 900)
    planted = [100, 300, 310, 600]
    for f in planted:
        d[f - 2 : f + 3] -= np.array([3, 7, 9.5, 7, 3])
    d[450:455] -= np.array([0.5, 1.5, 2.0, 1.5, 0.5])  # a squint, not a blink
    assert blink_events(d, min_separation=5).tolist() == planted
    assert 452 in blink_events(d, min_depth=0.15).tolist()
    assert blink_events(d, min_separation=20).tolist() == [100, 310, 600]


def test_measured_and_expected_table_and_field_errors() -> None:
    table = measured_and_expected(_participants(3, coupled=False, n=3), n_surrogates=50)
    assert len(table) == 12 and set(table.columns) == {
        "participant",
        "measure",
        "measured",
        "expected",
    }
    with pytest.raises(ValueError, match="offset"):
        measured_and_expected([SmileEvents("x", np.array([1.0, 9]), 10.0, 5.0)])


def test_place_blinks_by_the_guideline() -> None:
    # 30 fps clip: smile from 90 to 240. One blink 2 s before onset, one 0.25 s before offset.
    assert place_blinks(90, 240, 30, 300) == [30, 232]
    assert place_blinks(10, 100, 30, 150) == [92]  # no room for the early blink
    with pytest.raises(ValueError, match="before_offset_s"):
        place_blinks(90, 240, 30, 300, before_offset_s=0.6)


def _videos(rates: list[float], context_s: list[tuple[float, float]]) -> list[SmileEvents]:
    """Videos at 30 fps with evenly spaced blinks at the given rates (per minute)."""
    out = []
    for i, (rate, (before, after)) in enumerate(zip(rates, context_s, strict=True)):
        onset, smile = int(before * 30), 81  # Ch5: smiles of 81 frames on average
        n = onset + smile + int(after * 30) + 1
        blinks = np.arange(15, n, 30 * 60 / rate).round()
        out.append(SmileEvents(f"p{i}", blinks, float(onset), float(onset + smile), n_frames=n))
    return out


def test_screening_keeps_videos_with_30_s_around_the_smile_and_typical_blink_rates() -> None:
    # Ch5 §5.2: (a) at least 30 s before and after the smile; then participants whose blink
    # rate is more than one SD from the mean are excluded.
    rates = [33.0, 30, 36, 31, 35, 34, 32, 60, 10, 33]
    context = [(31.0, 31.0)] * 10
    context[3] = (29.0, 40.0)  # too little before the onset
    context[5] = (40.0, 29.5)  # too little after the offset
    kept, report = screen_participants(_videos(rates, context))
    steps = dict(zip(report["participant"], report["step"], strict=True))
    assert steps["p3"] == steps["p5"] == "inclusion"
    assert steps["p7"] == steps["p8"] == "blink_rate"  # 60 and 10 per minute
    assert [e.participant for e in kept] == ["p0", "p1", "p2", "p4", "p6", "p9"]
    included = report[report["step"] != "inclusion"]["blink_rate"]
    mean, sd = included.mean(), included.std(ddof=1)  # over the 8 videos that passed (a)
    for _, row in report[report["kept"]].iterrows():
        assert abs(row["blink_rate"] - mean) <= sd
    assert report.loc[report["participant"] == "p0", "blink_rate"].item() == pytest.approx(
        33.0, rel=0.05
    )
    # One side only: the infrequent blinker stays.
    kept_above, _ = screen_participants(_videos(rates, context), side="above")
    assert "p8" in {e.participant for e in kept_above} and "p7" not in {
        e.participant for e in kept_above
    }


def test_screening_needs_the_video_length_and_valid_choices() -> None:
    with pytest.raises(ValueError, match="n_frames"):
        screen_participants([SmileEvents("x", np.array([1.0]), 900.0, 980.0)])
    with pytest.raises(ValueError, match="side"):
        screen_participants(_videos([30.0], [(31.0, 31.0)]), side="below")
