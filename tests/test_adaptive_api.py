"""Adaptive procedures through the participant API: trials created as the session answers, their
clips rendered ahead by real worker processes (at 64 x 48 to be quick), on SQLite and PostgreSQL.

The observer is simulated: it answers "yes" (chooses the shorter blink) with the probability of a
logistic psychometric function of x, from a seeded generator.
"""

from __future__ import annotations

import math
import random
import subprocess
import sys
import time
import uuid
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest
from perceptlab.analysis.quest import QuestPlus
from perceptlab.analysis.staircase import Staircase
from perceptlab.server.store.db import make_engine
from perceptlab.server.store.models import Participant, Response, Trial
from sqlalchemy import func, select
from sqlalchemy.orm import Session
from taking_part import app_client

ROOT = Path(__file__).resolve().parent.parent

ALTERNATIVES = """
      alternatives:
        - {{name: shorter, offset: -1, make: {{model: blink, profile: {profile}, exemplar: 3}}}}
        - {{name: longer, offset: 1, make: {{model: blink, profile: {profile}, exemplar: 3}}}}
      yes_when: shorter
"""
STAIRCASE = (
    """
    - name: {name}
      method: staircase
      parameter: duration_frames
      grid: {{from: 7, to: 13, step: 1}}
      levels: {{profile: {profile}}}"""
    + ALTERNATIVES
    + """      start: {start}
      up: 1
      down: {down}
      steps: [2, 1]
      stop: {{reversals: 4, trials: 9}}
"""
)
QUEST = (
    """
    - name: quest
      method: quest
      parameter: duration_frames
      grid: {{from: 7, to: 13, step: 1}}
      levels: {{profile: {profile}}}"""
    + ALTERNATIVES
    + """      function: {{type: logistic, guess: 0.0, lapse: 0.02}}
      thresholds: {{from: 8, to: 12, step: 0.5}}
      slopes: [0.5, 1, 2]
      stop: {{trials: 8}}
"""
)
HEAD = """slug: {slug}
title: Adaptive test
trial: choice
choice: {{question: "Which blink looked more natural?"}}
clips: {{dir: clips-{slug}, fps: 30, width: 64, height: 48}}
adaptive:
  interleave: {interleave}
  procedures:"""


def two_staircases(slug: str = "stairs", interleave: str = "random") -> str:
    return (
        HEAD.format(slug=slug, interleave=interleave)
        + STAIRCASE.format(name="model", profile="model", start=8, down=1)
        + STAIRCASE.format(name="linear", profile="SL", start=12, down=2)
    )


def one_quest(slug: str = "quest") -> str:
    return HEAD.format(slug=slug, interleave="cycle") + QUEST.format(profile="model")


def site(tmp_path: Path, *designs: str) -> Path:
    folder = tmp_path / "experiments"
    folder.mkdir(parents=True, exist_ok=True)
    for text in designs:
        slug = text.split("\n", 1)[0].removeprefix("slug: ")
        (folder / f"{slug}.yaml").write_text(text)
    return folder


def observer(seed: int, threshold: float = 10.0, slope: float = 1.5):
    """P(yes | x) logistic around `threshold`: the simulated participant's answers."""
    rng = random.Random(seed)
    return lambda x: rng.random() < 1 / (1 + math.exp(-(x - threshold) * slope))


def state_of(client, token: str) -> dict:
    """The session's state, asked again while the server says its clips are being prepared."""
    for _ in range(60):
        reply = client.get(f"/api/participants/{token}")
        if reply.status_code != 503:
            assert reply.status_code == 200, reply.text
            return reply.json()
        assert reply.headers["Retry-After"] == "1"
        time.sleep(0.5)
    raise AssertionError("the clips were never ready")


def start(client, slug: str, browser: str) -> dict:
    """Start (or resume) a session as the page does, with its own resume secret: a start
    answered "retry" while the first clips are prepared is resumed by the next."""
    body = {"client_id": browser, "resume_secret": f"secret-of-{browser}"}
    for _ in range(60):
        reply = client.post(f"/api/e/{slug}/participants", json=body)
        if reply.status_code != 503:
            assert reply.status_code == 200, reply.text
            return reply.json()
        assert reply.headers["Retry-After"] == "1"
        time.sleep(0.5)
    raise AssertionError("the first clips were never ready")


def trial_row(database_url: str, token: str, index: int) -> Trial:
    with Session(make_engine(database_url)) as session:
        return session.scalar(
            select(Trial).join(Participant).where(Participant.token == token, Trial.index == index)
        )


def answered_trials(database_url: str, token: str) -> list[tuple[Trial, float]]:
    with Session(make_engine(database_url)) as session:
        return session.execute(
            select(Trial, Response.value)
            .join(Participant, Participant.id == Trial.participant_id)
            .outerjoin(Response, Response.trial_id == Trial.id)
            .where(Participant.token == token)
            .order_by(Trial.index)
        ).all()


def position(trial: Trial, name: str) -> int:
    """The position (1 first, 2 second) the alternative `name` was shown at."""
    shown = trial.alternatives if trial.order == "ab" else trial.alternatives[::-1]
    return 1 + [alternative["name"] for alternative in shown].index(name)


def answer(client, token: str, index: int, value: int, key: str | None = None):
    body = {
        "trial_index": index,
        "value": value,
        "rt_ms": 500,
        "plays": 1,
        "idempotency_key": key or uuid.uuid4().hex,
    }
    return client.post(f"/api/participants/{token}/responses", json=body)


def run_session(client, database_url: str, slug: str, seed: int) -> dict:
    """Start a session and answer it to its end as the simulated observer; the final state."""
    says_yes = observer(seed)
    state = start(client, slug, uuid.uuid4().hex)
    token = state["token"]
    assert state["adaptive"] is True
    while state["next_index"] is not None:
        index = state["next_index"]
        due = next(t for t in state["trials"] if t["index"] == index)
        assert len(due["clip_urls"]) == 2 and "missing" not in " ".join(due["clip_urls"])
        for url in due["clip_urls"]:
            assert client.get(url).status_code == 200
        trial = trial_row(database_url, token, index)
        chosen = "shorter" if says_yes(trial.x) else "longer"
        saved = answer(client, token, index, position(trial, chosen))
        assert saved.status_code == 200, saved.text
        following = saved.json()["next_index"]
        state = state_of(client, token)
        assert state["next_index"] == following
        assert state["max_trials"] == 18 or state["max_trials"] == 8
    done = client.post(f"/api/participants/{token}/complete")
    assert done.status_code == 200, done.text
    return state_of(client, token)


def test_two_interleaved_staircases_follow_their_rule_to_the_end(database_url, tmp_path):
    folder = site(tmp_path, two_staircases())
    with app_client(database_url, folder, render_workers=2) as client:
        state = run_session(client, database_url, "stairs", seed=7)
    rows = answered_trials(database_url, state["token"])
    assert rows and all(value is not None for _, value in rows)
    by_procedure: dict[str, list[tuple[Trial, float]]] = {"model": [], "linear": []}
    for trial, value in rows:
        by_procedure[trial.procedure].append((trial, value))
    assert all(by_procedure.values())  # both ran, interleaved
    params = {
        "model": dict(start=8, down=1),
        "linear": dict(start=12, down=2),
    }
    for name, trials in by_procedure.items():
        stair = Staircase(
            grid=range(7, 14), up=1, steps=[2, 1], stop_reversals=4, stop_trials=9, **params[name]
        )
        for trial, value in trials:
            assert trial.x == stair.value  # the server's x is the staircase's next value
            chosen = trial.alternatives[0 if (value == 1) == (trial.order == "ab") else 1]
            stair.update(chosen["name"] == "shorter")
            assert trial.levels == {"profile": "model" if name == "model" else "SL"}
        assert stair.value is None  # and it ran until it stopped
        orders = [trial.order for trial, _ in trials]
        assert abs(orders.count("ab") - orders.count("ba")) <= 1  # order balanced
    assert state["completed"] is True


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


def test_a_quest_session_runs_to_its_end(database_url, tmp_path):
    folder = site(tmp_path, one_quest())
    with app_client(database_url, folder, render_workers=2) as client:
        state = run_session(client, database_url, "quest", seed=3)
    rows = answered_trials(database_url, state["token"])
    assert len(rows) == 8
    quest = QuestPlus(
        grid=range(7, 14),
        thresholds=[8 + 0.5 * i for i in range(9)],
        slopes=[0.5, 1, 2],
        function="logistic",
        lapse=0.02,
        stop_trials=8,
    )
    for trial, value in rows:
        assert trial.x == quest.value
        chosen = trial.alternatives[0 if (value == 1) == (trial.order == "ab") else 1]
        quest.update(trial.x, chosen["name"] == "shorter")
    assert quest.value is None


def stimuli_build(design: Path) -> None:
    command = [sys.executable, "-m", "perceptlab", "stimuli", "build", "--quiet", str(design)]
    subprocess.run(command, check=True, cwd=ROOT, capture_output=True, text=True)


def test_with_rendering_off_the_grid_built_offline_serves_the_same_clips(database_url, tmp_path):
    on, off = site(tmp_path / "on", two_staircases()), site(tmp_path / "off", two_staircases())
    with app_client(database_url, off, render_workers=0) as client:
        refused = client.post("/api/e/stairs/participants", json={"client_id": "x" * 20})
        assert refused.status_code == 403, refused.text
        assert "perceptlab stimuli build" in refused.text
    with Session(make_engine(database_url)) as session:
        assert session.scalar(select(func.count()).select_from(Participant)) == 0

    stimuli_build(off / "stairs.yaml")
    with app_client(database_url, off, render_workers=0) as client:
        run_session(client, database_url, "stairs", seed=11)
    with app_client(database_url, on, render_workers=2) as client:
        run_session(client, database_url, "stairs", seed=11)
    rendered = sorted((on / "clips-stairs" / "adaptive").glob("*.mp4"))
    assert rendered
    for clip in rendered:  # on demand, the bytes of the offline build
        assert clip.read_bytes() == (off / "clips-stairs" / "adaptive" / clip.name).read_bytes()


@pytest.mark.parametrize("interleave", ["cycle"])
def test_cycled_procedures_take_turns(sqlite_url, tmp_path, interleave):
    folder = site(tmp_path, two_staircases(interleave=interleave))
    with app_client(sqlite_url, folder, render_workers=2) as client:
        state = run_session(client, sqlite_url, "stairs", seed=5)
    procedures = [trial.procedure for trial, _ in answered_trials(sqlite_url, state["token"])]
    both = min(procedures.count("model"), procedures.count("linear"))
    assert procedures[: 2 * both] == ["model", "linear"] * both
