"""The figures of the dashboard's data-quality pictures in the roster's reply (`quality.py`):
response times binned, each session's spread of ratings, failed catch trials, the cells'
quotas; pilot sessions in none of them."""

from __future__ import annotations

import uuid

from helpers.taking_part import app_client, participant, started
from perceptlab.server.store.models import Trial
from sqlalchemy import select

TOKEN = "t0ken-for-the-quality-figures"
BEARER = {"Authorization": f"Bearer {TOKEN}"}


def catch_indices(client, state: dict) -> set[int]:
    number = participant(client, state).id
    with client.app.state.db.sessions() as session:
        query = select(Trial.index).where(Trial.participant_id == number, Trial.catch.is_(True))
        return set(session.scalars(query))


def answer_every_trial(client, state: dict, value_of, rt_ms: float, catch_value: int) -> int:
    """Answer each trial (`value_of(i)` on the i-th main trial); how many main trials."""
    catches = catch_indices(client, state)
    main = 0
    for trial in state["trials"]:
        is_catch = trial["index"] in catches
        body = {
            "trial_index": trial["index"],
            "value": catch_value if is_catch else value_of(main),
            "rt_ms": rt_ms,
            "plays": 1,
            "idempotency_key": uuid.uuid4().hex,
        }
        reply = client.post(f"/api/participants/{state['token']}/responses", json=body)
        assert reply.status_code == 200, reply.text
        main += not is_catch
    return main


def test_rt_bins_spread_and_catch_failures_per_session(database_url, experiments_dir):
    with app_client(database_url, experiments_dir, admin_token=TOKEN) as client:
        liner, careful = started(client, "quality-test"), started(client, "quality-test")
        pilot = started(client, "quality-test", pilot=True)
        # The same answer everywhere, quickly, and the catch trial (answer 1) missed.
        main = answer_every_trial(client, liner, lambda i: 7, rt_ms=300, catch_value=7)
        # Varied answers, slowly (past the last bin), the catch trial right.
        answer_every_trial(client, careful, lambda i: 1 + i % 3, rt_ms=9000, catch_value=1)
        answer_every_trial(client, pilot, lambda i: 4, rt_ms=1000, catch_value=7)
        reply = client.get("/admin/e/quality-test/participants", headers=BEARER)
        assert reply.status_code == 200, reply.text
        figures = reply.json()["quality"]
        a, b = (str(participant(client, s).id) for s in (liner, careful))
    rt = figures["rt"]
    assert (rt["bin_ms"], rt["max_ms"]) == (250, 5000)
    assert len(rt["counts"]) == 21 and sum(rt["counts"]) == 2 * main  # the pilot's are not in
    assert rt["counts"][1] == main and rt["counts"][-1] == main  # 300 ms; 9000 ms capped
    assert figures["spread"][a] == 0 and figures["spread"][b] > 0
    assert set(figures["spread"]) == {a, b}
    assert figures["catch"] == {"trials": 1, "failed": {a: 1, b: 0}}
    assert figures["cells"] == [{"between": {}, "quota": None}]
    assert figures["clip_ms"] and figures["clip_ms"] > 0  # the clips' own length (MP4 header)


def test_an_unchanged_poll_carries_no_figures(database_url, experiments_dir):
    with app_client(database_url, experiments_dir, admin_token=TOKEN) as client:
        started(client, "quality-test")
        first = client.get("/admin/e/quality-test/participants", headers=BEARER).json()
        assert first["quality"]["rt"]["counts"] == [0] * 21 and first["quality"]["spread"] == {}
        again = client.get(
            f"/admin/e/quality-test/participants?since={first['stamp']}", headers=BEARER
        )
        assert again.json() == {"stamp": first["stamp"], "unchanged": True}


def test_the_number_a_study_wants_is_its_quotas_or_its_declared_target_or_none():
    from helpers.paths import ROOT
    from perceptlab.server.design.loading import load_design
    from perceptlab.server.review.quality import wanted as wanted_by

    def wanted(path):
        return wanted_by(load_design(path, check_files=False).design)

    assert wanted(ROOT / "tests/designs/assign-test.yaml") == 60  # quota 20 x 3 cells
    assert wanted(ROOT / "experiments/demo.yaml") == 10  # target_participants: 10
    assert wanted(ROOT / "tests/designs/quota-panel.yaml") == 30  # quota 10 x 3 cells
    assert wanted(ROOT / "tests/designs/prolific-test.yaml") is None  # names neither
