"""Adaptive procedures through the participant API: trials created as the session answers, on
SQLite and PostgreSQL (their clips: test_adaptive_clips.py).

The observer is simulated: it answers "yes" (chooses the shorter blink) with the probability of a
logistic psychometric function of x, from a seeded generator.
"""

from __future__ import annotations

import uuid
from concurrent.futures import ThreadPoolExecutor

import pytest
from helpers.adaptive_sessions import (
    STAIRCASE,
    answer,
    answered_trials,
    exported,
    observer,
    one_quest,
    position,
    run_session,
    site,
    start,
    state_of,
    trial_row,
    two_staircases,
)
from helpers.clips import build_design_clips
from helpers.taking_part import app_client
from perceptlab.analysis import QuestPlus, Staircase
from perceptlab.server.catalog.clips import mp4_seconds
from perceptlab.server.store.db import make_engine
from perceptlab.server.store.models import Participant
from sqlalchemy import select
from sqlalchemy.orm import Session


@pytest.mark.slow
def test_two_interleaved_staircases_follow_their_rule_to_the_end(database_url, tmp_path):
    folder = site(tmp_path, two_staircases())
    with app_client(database_url, folder, render_workers=2) as client:
        state = run_session(client, database_url, "stairs", seed=7)
    assert state["completed"] is True
    rows = exported(database_url, "stairs")
    assert len(rows) == len(state["trials"])
    params = {"model": dict(start=8, down=1, profile="model"), "linear": dict(start=12, down=2)}
    params["linear"]["profile"] = "SL"
    for name, settings in params.items():
        mine = [row for row in rows if row["procedure"] == name]
        assert mine  # both ran, interleaved
        assert {row["profile"] for row in mine} == {settings.pop("profile")}
        stair = Staircase(
            grid=range(7, 14), up=1, steps=[2, 1], stop_reversals=4, stop_trials=9, **settings
        )
        for row in mine:
            assert row["x"] == stair.value  # the server's x is the staircase's next value
            assert row["yes"] == int(row["chosen"] == "shorter")
            stair.update(row["yes"] == 1)
        assert stair.value is None  # and it ran until it stopped
        orders = [row["order"] for row in mine]
        assert abs(orders.count("ab") - orders.count("ba")) <= 1  # order balanced
    # every answered trial's two clips count in the session's minimum playing time
    clips = folder / "clips-stairs"
    played = [
        mp4_seconds(clips / alternative["file"])
        for trial, _ in answered_trials(database_url, state["token"])
        for alternative in trial.alternatives
    ]
    with Session(make_engine(database_url)) as session:
        stored = session.scalar(
            select(Participant.min_seconds).where(Participant.token == state["token"])
        )
    assert min(played) > 1 and stored == pytest.approx(sum(played))


@pytest.mark.slow
def test_a_repeated_answer_and_twenty_concurrent_ones_create_one_next_trial(database_url, tmp_path):
    folder = site(tmp_path, two_staircases())
    with app_client(database_url, folder, render_workers=2) as client:
        token = start(client, "stairs", "c" * 20)["token"]
        first = answer(client, token, 0, 1, key="k" * 20)
        again = answer(client, token, 0, 1, key="k" * 20)
        assert first.json()["next_index"] == 1 and first.json()["duplicate"] is False
        assert again.json()["duplicate"] is True and again.json()["next_index"] == 1
        assert len(answered_trials(database_url, token)) == 2

        keys = ["same-key-for-half"] * 10 + [uuid.uuid4().hex for _ in range(10)]
        with ThreadPoolExecutor(20) as pool:
            replies = list(pool.map(lambda key: answer(client, token, 1, 2, key=key), keys))
        statuses = sorted(reply.status_code for reply in replies)
        assert set(statuses) <= {200, 409}, [reply.text for reply in replies]
        stored = [r.json() for r in replies if r.status_code == 200 and not r.json()["duplicate"]]
        assert len(stored) == 1
        assert {r.json()["next_index"] for r in replies if r.status_code == 200} == {2}
        rows = answered_trials(database_url, token)
        assert [trial.index for trial, _ in rows] == [0, 1, 2]

        # resume: the state, asked again or by a new start of the same browser, gives the
        # same trial due with the same clips
        seen = state_of(client, token)
        assert seen["next_index"] == 2
        assert state_of(client, token)["trials"] == seen["trials"]
        assert start(client, "stairs", "c" * 20)["trials"] == seen["trials"]


@pytest.mark.slow
def test_a_quest_session_runs_to_its_end(database_url, tmp_path):
    folder = site(tmp_path, one_quest())
    with app_client(database_url, folder, render_workers=2) as client:
        run_session(client, database_url, "quest", seed=3, most=8)
    rows = exported(database_url, "quest")
    assert len(rows) == 8
    quest = QuestPlus(
        grid=range(7, 14),
        thresholds=[8 + 0.5 * i for i in range(9)],
        slopes=[0.5, 1, 2],
        function="logistic",
        lapse=0.02,
        stop_trials=8,
    )
    for row in rows:
        assert row["x"] == quest.value  # the server's x is QUEST+'s next value
        quest.update(row["x"], row["yes"] == 1)
    assert quest.value is None


@pytest.mark.slow
@pytest.mark.parametrize("interleave", ["cycle"])
def test_cycled_procedures_take_turns(sqlite_url, tmp_path, interleave):
    folder = site(tmp_path, two_staircases(interleave=interleave))
    with app_client(sqlite_url, folder, render_workers=2) as client:
        state = run_session(client, sqlite_url, "stairs", seed=5)
    procedures = [trial.procedure for trial, _ in answered_trials(sqlite_url, state["token"])]
    both = min(procedures.count("model"), procedures.count("linear"))
    assert procedures[: 2 * both] == ["model", "linear"] * both


MIXED = """slug: mixed
title: Fixed pairs, then a staircase
trial: choice
choice: {question: "Which blink looked more natural?"}
clips: {dir: clips-mixed, fps: 30, width: 64, height: 48}
factors: [{name: profile, levels: [model, SL]}]
stimuli:
  - {id: m, file: m.mp4, levels: {profile: model}, make: {model: placeholder}}
  - {id: s, file: s.mp4, levels: {profile: SL}, make: {model: placeholder}}
practice:
  stimuli:
    - {id: pa, file: pa.mp4, make: {model: placeholder}}
    - {id: pb, file: pb.mp4, make: {model: placeholder}}
  pairs: [[pa, pb]]
pairs: {compare: profile, counterbalance: true}
adaptive:
  procedures:""" + STAIRCASE.format(name="model", profile="model", start=8, down=1)


@pytest.mark.slow
def test_a_staircase_after_practice_and_fixed_pairs(database_url, tmp_path):
    folder = site(tmp_path, MIXED)
    build_design_clips(folder / "mixed.yaml")
    with app_client(database_url, folder, render_workers=2) as client:
        state = start(client, "mixed", "m" * 20)
        token = state["token"]
        assert state["max_trials"] == 1 + 2 + 9  # practice, both orders of the pair, stop.trials
        assert [t["index"] for t in state["trials"]] == [0, 1, 2, 3]  # the first adaptive one
        for index in (0, 1, 2):
            assert answer(client, token, index, 1).json()["next_index"] == index + 1
        assert client.post(f"/api/participants/{token}/complete").status_code == 409
        final = run_session(client, database_url, "mixed", seed=2, most=12, browser="m" * 20)
    blocks = [(trial.procedure, trial.block) for trial, _ in answered_trials(database_url, token)]
    assert blocks[:3] == [(None, 0), (None, 1), (None, 1)]
    assert {block for procedure, block in blocks[3:]} == {2}  # the block after the pairs'
    assert final["completed"] is True


@pytest.mark.slow
def test_a_design_edited_mid_session_keeps_the_started_sessions_procedures(database_url, tmp_path):
    # A session started on version 1 goes on by version 1's staircases after the design is
    # edited (other starts, other steps) and reloaded; a new participant starts on version 2.
    folder = site(tmp_path, two_staircases())
    says_yes = observer(3)
    with app_client(database_url, folder, render_workers=1) as client:
        state = start(client, "stairs", "before-the-edit")
        token = state["token"]
        for _ in range(3):
            index = state["next_index"]
            trial = trial_row(database_url, token, index)
            chosen = "shorter" if says_yes(trial.x) else "longer"
            assert answer(client, token, index, position(trial, chosen)).status_code == 200
            state = state_of(client, token)
        edited = two_staircases().replace("start: 8", "start: 10").replace("[2, 1]", "[1]")
        (folder / "stairs.yaml").write_text(edited)
        client.app.state.registry.reload()
        while state["next_index"] is not None:  # the rest of the session, after the edit
            index = state["next_index"]
            trial = trial_row(database_url, token, index)
            chosen = "shorter" if says_yes(trial.x) else "longer"
            assert answer(client, token, index, position(trial, chosen)).status_code == 200
            state = state_of(client, token)
        newcomer = start(client, "stairs", "after-the-edit")
        assert newcomer["version"] == 2 and state["version"] == 1
        first = trial_row(database_url, newcomer["token"], newcomer["next_index"])
        assert first.x in (10.0, 12.0)  # version 2's starts (model 10, linear 12)
    rows = [row for row in exported(database_url, "stairs") if row["version"] == 1]
    for name, settings in {
        "model": dict(start=8, down=1),
        "linear": dict(start=12, down=2),
    }.items():
        stair = Staircase(
            grid=range(7, 14), up=1, steps=[2, 1], stop_reversals=4, stop_trials=9, **settings
        )
        for row in (row for row in rows if row["procedure"] == name):
            assert row["x"] == stair.value  # version 1's rule, before and after the edit
            stair.update(row["yes"] == 1)
        assert stair.value is None
