"""Adaptive procedures through the participant API: trials created as the session answers, their
clips rendered ahead by real worker processes (at 64 x 48 to be quick), on SQLite and PostgreSQL.

The observer is simulated: it answers "yes" (chooses the shorter blink) with the probability of a
logistic psychometric function of x, from a seeded generator.
"""

from __future__ import annotations

import asyncio
import math
import random
import subprocess
import sys
import time
import uuid
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest
from helpers.clips import build_design_clips
from helpers.paths import ROOT
from helpers.servers import LiveServer
from helpers.taking_part import app_client
from perceptlab.analysis import QuestPlus, Staircase
from perceptlab.server.catalog.clips import mp4_seconds
from perceptlab.server.data.export import export_rows
from perceptlab.server.design.adaptive import alternative_make, clip_file
from perceptlab.server.design.loading import load_design
from perceptlab.server.planning.bots import simulate
from perceptlab.server.store.db import make_engine
from perceptlab.server.store.models import Participant, Response, Trial
from sqlalchemy import func, select
from sqlalchemy.orm import Session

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
factors: [{{name: profile, levels: [model, SL]}}]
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


def exported(database_url: str, slug: str) -> list[dict]:
    """The export's rows (one per answer), as `perceptlab export` writes them."""
    with Session(make_engine(database_url)) as session:
        return export_rows(session, slug)[1]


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


def run_session(
    client, database_url: str, slug: str, seed: int, most: int = 18, browser: str | None = None
) -> dict:
    """Start (or resume) a session and answer it to its end as the simulated observer; the
    final state."""
    says_yes = observer(seed)
    state = start(client, slug, browser or uuid.uuid4().hex)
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
        assert state["max_trials"] == most  # every procedure's stop.trials
    done = client.post(f"/api/participants/{token}/complete")
    assert done.status_code == 200, done.text
    return state_of(client, token)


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


def stimuli_build(design: Path) -> None:
    command = [sys.executable, "-m", "perceptlab", "stimuli", "build", "--quiet", str(design)]
    subprocess.run(command, check=True, cwd=ROOT, capture_output=True, text=True)


@pytest.mark.slow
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

    # A grid clip gone while a session runs: its state says so rather than "retry".
    with app_client(database_url, off, render_workers=0) as client:
        token = start(client, "stairs", "g" * 20)["token"]
        for alternative in trial_row(database_url, token, 0).alternatives:
            (off / "clips-stairs" / alternative["file"]).unlink()
        gone = client.get(f"/api/participants/{token}")
        assert gone.status_code == 404, gone.text
        assert "not built and rendering is off" in gone.json()["detail"][0]["msg"]


@pytest.mark.slow
@pytest.mark.parametrize("interleave", ["cycle"])
def test_cycled_procedures_take_turns(sqlite_url, tmp_path, interleave):
    folder = site(tmp_path, two_staircases(interleave=interleave))
    with app_client(sqlite_url, folder, render_workers=2) as client:
        state = run_session(client, sqlite_url, "stairs", seed=5)
    procedures = [trial.procedure for trial, _ in answered_trials(sqlite_url, state["token"])]
    both = min(procedures.count("model"), procedures.count("linear"))
    assert procedures[: 2 * both] == ["model", "linear"] * both


RATING = """slug: rating
title: Rating beside an adaptive design
scale: {type: likert, points: 7}
clips: {dir: clips-rating, fps: 30, width: 64, height: 48}
stimuli:
  - {id: s1, file: s1.mp4, make: {model: placeholder}}
  - {id: s2, file: s2.mp4, make: {model: placeholder}}
"""


@pytest.mark.slow
def test_rating_answers_after_adaptive_ones_on_the_same_connection_are_stored(
    database_url, tmp_path
):
    """The adaptive save turns its pooled connection's autocommit off for its transaction: the
    pool must give it back in autocommit, or the next one-statement save would be rolled back."""
    folder = site(tmp_path, two_staircases(), RATING)
    build_design_clips(folder / "rating.yaml")
    with app_client(database_url, folder, render_workers=2, db_threads=1) as client:
        token = start(client, "stairs", "a" * 20)["token"]
        assert answer(client, token, 0, 1).status_code == 200
        rating = client.post("/api/e/rating/participants", json={"client_id": "r" * 20}).json()
        for index in (0, 1):  # the first through the checked path, the second the fast one
            assert answer(client, rating["token"], index, 4).status_code == 200
            assert answer(client, token, index + 1, 2).status_code == 200
    with Session(make_engine(database_url)) as session:
        assert session.scalar(select(func.count()).select_from(Response)) == 5


@pytest.mark.slow
def test_a_clip_another_server_process_rendered_is_served_here(sqlite_url, tmp_path):
    folder = site(tmp_path, two_staircases())
    with (
        app_client(sqlite_url, folder, render_workers=0) as other,
        app_client(sqlite_url, folder, render_workers=2) as renderer,
    ):
        state = start(renderer, "stairs", "b" * 20)
        for url in state["trials"][0]["clip_urls"]:  # missing when `other` loaded the design
            assert other.get(url).status_code == 200


@pytest.mark.slow
def test_the_clips_the_next_trial_may_play_are_rendered_before_it_is_asked_for(
    sqlite_url, tmp_path
):
    folder = site(tmp_path, two_staircases())
    design = load_design(folder / "stairs.yaml", check_files=False).design
    procedures = {procedure.name: procedure for procedure in design.adaptive.procedures}
    clips = folder / "clips-stairs"
    with app_client(sqlite_url, folder, render_workers=2) as client:
        token = start(client, "stairs", "p" * 20)["token"]
        for index in range(3):
            assert answer(client, token, index, 1 + index % 2).status_code == 200
        # Trial 3 is created, not asked for: its clips, and those of every trial that can
        # follow it, are rendered ahead all the same.
        rows = answered_trials(sqlite_url, token)
        due = rows[-1][0]
        expected = []
        for name, procedure in procedures.items():
            stair = Staircase(
                grid=range(7, 14),
                up=1,
                steps=[2, 1],
                stop_reversals=4,
                stop_trials=9,
                start=procedure.start,
                down=procedure.down,
            )
            for trial, value in rows[:-1]:
                if trial.procedure == name:
                    chosen = trial.alternatives[0 if (value == 1) == (trial.order == "ab") else 1]
                    stair.update(chosen["name"] == "shorter")
            values = [stair.value] + (list(stair.candidates) if name == due.procedure else [])
            for x in values:
                for alternative in procedure.alternatives:
                    make = alternative_make(procedure, alternative, x)
                    expected.append(clips / clip_file(make, design.clips))
        assert len(expected) >= 6
        deadline = time.monotonic() + 20
        while not all(path.is_file() for path in expected) and time.monotonic() < deadline:
            time.sleep(0.1)
        assert [path for path in expected if not path.is_file()] == []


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
def test_clips_not_ready_are_answered_retry_and_the_start_resumed(
    sqlite_url, tmp_path, monkeypatch
):
    """With no time to wait, a state whose clips are still rendering is a 503 saying so; a
    start carrying the page's resume secret is too (its retry resumes the same session), a start
    without one is answered with the trial's clips not named yet (the secret is in that reply)."""
    from perceptlab.server.catalog import adaptive_clips

    monkeypatch.setattr(adaptive_clips, "WAIT_S", 0.0)
    folder = site(tmp_path, two_staircases())
    with app_client(sqlite_url, folder, render_workers=1) as client:
        body = {"client_id": "w" * 20, "resume_secret": "s" * 22}
        first = client.post("/api/e/stairs/participants", json=body)
        assert first.status_code == 503, first.text
        assert first.headers["Retry-After"] == "1"
        assert first.json()["detail"][0]["msg"] == "the next clips are being prepared"
        bare = client.post("/api/e/stairs/participants", json={"client_id": "v" * 20})
        assert bare.status_code == 200 and bare.json()["resume_secret"]
        assert bare.json()["trials"][0]["clip_urls"] is not None
        monkeypatch.setattr(adaptive_clips, "WAIT_S", 10.0)
        resumed = client.post("/api/e/stairs/participants", json=body).json()
        assert "missing" not in " ".join(resumed["trials"][0]["clip_urls"])
        later = state_of(client, bare.json()["token"])["trials"][0]["clip_urls"]
        assert "missing" not in " ".join(later) and len(later) == 2
    with Session(make_engine(sqlite_url)) as session:
        assert session.scalar(select(func.count()).select_from(Participant)) == 2


@pytest.mark.slow
def test_simulated_participants_run_adaptive_sessions_to_their_end(sqlite_url, tmp_path):
    folder = site(tmp_path, two_staircases())
    server = LiveServer(
        sqlite_url,
        folder,
        PERCEPTLAB_RENDER_WORKERS="2",
        PERCEPTLAB_RATE_LIMIT_EXEMPT='["127.0.0.1"]',
    )
    server.start()
    try:
        summary = asyncio.run(simulate(server.url, "stairs", 3, 3, seed=4, deadline_s=60))
    finally:
        server.stop()
    assert summary["completed"] == 3, summary
    rows = exported(sqlite_url, "stairs")
    per_session = {row["participant"] for row in rows}
    assert len(per_session) == 3 and all(row["procedure"] for row in rows)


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
