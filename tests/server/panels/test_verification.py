"""A Prolific design whose server has an API token holds places only for a PROLIFIC_PID with an
active submission in the study the link names, that study being this experiment's; made-up ids
of the right format get neither a place nor a code; Prolific out of reach refuses new starts
with a 503 the page retries. Against the suite's loopback Prolific, on SQLite and PostgreSQL."""

from __future__ import annotations

import uuid
from concurrent.futures import ThreadPoolExecutor

import pytest
from helpers.prolific_fake import TOKEN, FakeProlific
from helpers.servers import free_port
from helpers.taking_part import answer_all, app_client, backdate, begin, finish, participant
from perceptlab.server.store.models import Participant
from sqlalchemy import func, select

SLUG = "quota-panel"  # three cells of ten


@pytest.fixture(scope="module")
def prolific():
    fake = FakeProlific().start()
    yield fake
    fake.stop()


@pytest.fixture
def fake(prolific):
    prolific.reset()
    return prolific


def checked_app(database_url, experiments_dir, url):
    return app_client(database_url, experiments_dir, prolific_api_token=TOKEN, prolific_api_url=url)


@pytest.fixture
def client(database_url, experiments_dir, fake):
    with checked_app(database_url, experiments_dir, fake.url) as test_client:
        yield test_client


def pid() -> str:
    return uuid.uuid4().hex[:24]


def people(client) -> int:
    with client.app.state.db.sessions() as session:
        return session.scalar(select(func.count()).select_from(Participant))


def listings(fake) -> int:
    return sum(path == "/api/v1/submissions/" for _, path, _ in fake.state.requests)


def test_made_up_ids_take_no_place_and_no_code_real_ones_do(client, fake):
    study = fake.state.add_study(
        f"https://lab.example/e/{SLUG}?PROLIFIC_PID={{{{%PROLIFIC_PID%}}}}"
    )
    real = [pid() for _ in range(4)]
    for person in real:
        fake.state.add_submission(study["id"], person, status="ACTIVE", completed_at=None)
    fake.state.add_submission(study["id"], pid(), status="RETURNED")  # no longer taking it
    made_up = [pid() for _ in range(100)]
    with ThreadPoolExecutor(20) as pool:  # as a flood sends them: at once
        replies = list(
            pool.map(lambda p: begin(client, SLUG, prolific=p, STUDY_ID=study["id"]), made_up)
        )
    assert {reply.status_code for reply in replies} == {403}
    said = replies[0].json()["detail"][0]
    assert said["loc"] == ["panel", "PROLIFIC_PID"] and said["type"] == "excluded"
    assert "Prolific has no session of this PROLIFIC_PID in this study" in said["msg"]
    assert people(client) == 0
    assert listings(fake) < len(made_up)  # a miss shares a listing with the misses beside it
    # The real ones take places and get the code, however many share one address.
    client.app.state.settings.rate_limit_exempt = []
    for person in real:
        state = begin(client, SLUG, prolific=person, STUDY_ID=study["id"]).json()
        answer_all(client, state)
        backdate(client, state, minutes=2)
        done = finish(client, state)
        assert done.status_code == 200 and done.json()["redirect_url"].endswith("cc=QU0TA")
        assert participant(client, state).panel["PROLIFIC_PID"] == person
    # An upper-case copy of a real id is that person, who is already taking part.
    copy = begin(client, SLUG, prolific=real[0].upper(), STUDY_ID=study["id"])
    assert copy.status_code == 403 and copy.json()["detail"][0]["loc"] == ["resume_secret"]
    assert people(client) == 4


def test_someone_who_has_just_opened_the_study_is_found(client, fake):
    study = fake.state.add_study(f"https://lab.example/e/{SLUG}")
    first = pid()
    fake.state.add_submission(study["id"], first, status="ACTIVE")
    assert begin(client, SLUG, prolific=first, STUDY_ID=study["id"]).status_code == 200
    newcomer = pid()  # opens the study on Prolific a moment after the listing was cached
    fake.state.add_submission(study["id"], newcomer, status="ACTIVE")
    assert begin(client, SLUG, prolific=newcomer, STUDY_ID=study["id"]).status_code == 200


def test_the_study_must_be_this_experiments_and_named_by_the_link(client, fake):
    other = fake.state.add_study("https://lab.example/e/prolific-test")
    person = pid()
    fake.state.add_submission(other["id"], person, status="ACTIVE")
    for study_id, status, field in (
        (other["id"], 403, "STUDY_ID"),  # a study of the account, but another experiment's
        ("0" * 24, 403, "STUDY_ID"),  # no study this token can read
        (None, 422, "STUDY_ID"),  # the link lost its STUDY_ID
        ("../../api", 422, "STUDY_ID"),
    ):
        extra = {} if study_id is None else {"STUDY_ID": study_id}
        reply = begin(client, SLUG, prolific=person, **extra)
        assert reply.status_code == status, (study_id, reply.text)
        assert reply.json()["detail"][0]["loc"] == ["panel", field]
    assert people(client) == 0
    assert begin(client, SLUG, pilot=True).status_code == 200  # a pilot needs no panel at all


def test_prolific_out_of_reach_refuses_new_starts_for_a_retry(database_url, experiments_dir):
    closed = f"http://127.0.0.1:{free_port()}"  # nothing listens there
    with checked_app(database_url, experiments_dir, closed) as client:
        reply = begin(client, SLUG, prolific=pid(), STUDY_ID="0" * 24)
        assert reply.status_code == 503 and reply.headers["retry-after"] == "30"
        said = reply.json()["detail"][0]["msg"]
        assert said.startswith("your place cannot be confirmed with Prolific just now")
        assert people(client) == 0


def test_without_a_token_a_prolific_design_takes_ids_of_the_format(database_url, experiments_dir):
    with app_client(database_url, experiments_dir) as client:
        assert begin(client, SLUG, prolific=pid()).status_code == 200
        assert begin(client, SLUG, prolific="made-up").status_code == 422
