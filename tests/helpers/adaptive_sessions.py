"""Adaptive sessions through the participant API, for the tests of adaptive procedures and
of their clips: designs, a simulated observer, and the steps of a session.
"""

from __future__ import annotations

import math
import random
import subprocess
import sys
import time
import uuid
from pathlib import Path

from perceptlab.server.data.export import export_rows
from perceptlab.server.store.db import make_engine
from perceptlab.server.store.models import Participant, Response, Trial
from sqlalchemy import select
from sqlalchemy.orm import Session

from helpers.paths import ROOT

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


def stimuli_build(design: Path) -> None:
    command = [sys.executable, "-m", "perceptlab", "stimuli", "build", "--quiet", str(design)]
    subprocess.run(command, check=True, cwd=ROOT, capture_output=True, text=True)
