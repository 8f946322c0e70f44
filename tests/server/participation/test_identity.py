"""Identity bound to the panel id, resume only with the browser's secret, plausible timing
before a completion code, and the codes listed with the panel ids (export, `perceptlab codes`,
dashboard). On SQLite and PostgreSQL."""

from __future__ import annotations

import json
import re
import uuid

import pytest
from helpers.taking_part import (
    answer_all,
    app_client,
    backdate,
    begin,
    finish,
    participant,
    started,
)
from perceptlab.server.data.export import export_rows

TOKEN = "t0ken-for-the-identity-tests"


@pytest.fixture
def client(database_url, experiments_dir):
    with app_client(database_url, experiments_dir, admin_token=TOKEN) as test_client:
        yield test_client


def pid() -> str:
    return uuid.uuid4().hex[:24]  # a Prolific id is 24 hex digits


def test_the_participant_is_the_panel_id_and_the_client_id_only_the_browsers(client):
    person = pid()
    state = started(client, "prolific-test", prolific=person, browser="browser-a", STUDY_ID="st1")
    stored = participant(client, state)
    assert stored.client_id == f"prolific:{person}" and stored.browser_id == "browser-a"
    assert stored.panel == {"PROLIFIC_PID": person, "STUDY_ID": "st1"}
    # Another client id with the same panel id is the same person, not a second session.
    again = begin(client, "prolific-test", prolific=person, browser="browser-b")
    assert again.status_code == 403 and state["token"] not in again.text
    worker = started(client, "mturk-test", browser="b-1", workerId="A1W42", assignmentId="A7")
    assert participant(client, worker).client_id == "mturk:A1W42"
    member = started(client, "custom-test", browser="b-2", pid="member-42")
    assert participant(client, member).client_id == "custom:member-42"


def test_a_known_panel_id_without_the_browsers_secret_gets_no_token_progress_or_code(client):
    person, secret = pid(), "a-secret-only-my-browser-holds-1"
    state = started(client, "prolific-test", prolific=person, secret=secret)
    answer_all(client, state)
    backdate(client, state, minutes=1)
    assert finish(client, state).json()["completion_code"] == "C0MPL3TE"
    for attempt in (
        {"prolific": person},  # the panel id, from any browser
        {"prolific": person, "secret": "a-guessed-secret-of-32-characters"},
        {"browser": person},  # the panel id posted as the client id: not a panel id at all
    ):
        reply = begin(client, "prolific-test", **attempt)
        assert reply.status_code == 403, attempt
        for secret_part in (state["token"], "C0MPL3TE", '"answered"'):
            assert secret_part not in reply.text
    refused = begin(client, "prolific-test", prolific=person).json()["detail"][0]
    assert refused["loc"] == ["resume_secret"]
    assert "continue it in the browser where you started" in refused["msg"]
    resumed = started(client, "prolific-test", prolific=person, secret=secret)
    assert resumed["token"] == state["token"] and resumed["completion_code"] == "C0MPL3TE"
    # Without a secret of its own the browser is given one, once, and only it resumes.
    other = started(client, "prolific-test", prolific=pid())
    made = other["resume_secret"]
    assert made and len(made) >= 32
    same = started(
        client,
        "prolific-test",
        prolific=participant(client, other).panel["PROLIFIC_PID"],
        secret=made,
    )
    assert same["token"] == other["token"] and same["resume_secret"] is None


def test_a_second_panel_id_from_the_same_browser_is_flagged(client):
    first = started(client, "prolific-test", prolific=pid(), browser="shared-browser")
    second = started(client, "prolific-test", prolific=pid(), browser="shared-browser")
    number = participant(client, first).id
    assert participant(client, second).same_browser_as == number
    assert participant(client, first).same_browser_as is None
    for state in (first, second):
        answer_all(client, state)
        backdate(client, state, minutes=1)
        assert finish(client, state).status_code == 200
    with client.app.state.db.sessions() as session:
        columns, rows = export_rows(session, "prolific-test")
    flagged = {row["participant"]: row["same_browser_as"] for row in rows}
    assert flagged == {number: None, participant(client, second).id: number}
    codes = client.get("/admin/e/prolific-test", headers=admin()).json()["codes"]
    assert [row["flags"] for row in codes] == ["", f"same browser as participant {number}"]


def test_someone_of_an_excluded_experiment_is_turned_away_by_panel_id_or_by_browser(client):
    person = pid()
    started(client, "prolific-test", prolific=person, browser="browser-p1")
    # assign-test (a link design) excludes prolific-test's participants: this browser took it.
    refused = begin(client, "assign-test", browser="browser-p1")
    assert refused.status_code == 403 and refused.json()["detail"][0]["type"] == "excluded"
    assert begin(client, "assign-test", browser="browser-p2").status_code == 200


def test_a_start_without_a_valid_panel_id_is_refused_clearly(client):
    missing = begin(client, "prolific-test").json()["detail"][0]
    assert missing["loc"] == ["panel", "PROLIFIC_PID"]
    assert missing["msg"].startswith("this study is taken through Prolific")
    unfilled = begin(client, "prolific-test", prolific="{{%PROLIFIC_PID%}}")
    assert unfilled.status_code == 422
    assert unfilled.json()["detail"][0]["loc"] == ["panel", "PROLIFIC_PID"]
    preview = begin(
        client, "mturk-test", workerId="A1W1", assignmentId="ASSIGNMENT_ID_NOT_AVAILABLE"
    )
    assert preview.status_code == 403 and "accept the task" in preview.json()["detail"][0]["msg"]
    assert begin(client, "custom-test", wave="3").status_code == 403  # no `pid`


def test_a_panel_completion_needs_the_time_its_clips_take_to_play(client):
    state = started(client, "prolific-test", prolific=pid())
    stored = participant(client, state)
    # Three placeholder clips of 36 frames at 30 fps (the manifest's frames / fps): 3.6 s.
    assert stored.min_seconds == pytest.approx(3 * 36 / 30)
    answer_all(client, state)  # scripted: every rt_ms 0, a fraction of a second in all
    early = finish(client, state)
    assert early.status_code == 409 and "C0MPL3TE" not in early.text
    assert "faster than its clips can be played" in early.json()["detail"][0]["msg"]
    backdate(client, state, minutes=3.3 / 60)  # 3.3 s: more than 90 % of 3.6 s
    done = finish(client, state)
    assert done.status_code == 200 and done.json()["redirect_url"].endswith("cc=C0MPL3TE")
    # A link design completes (nothing is paid) and the listing flags it.
    quick = started(client, "assign-test")
    answer_all(client, quick)
    code = finish(client, quick).json()["completion_code"]
    [row] = client.get("/admin/e/assign-test", headers=admin()).json()["codes"]
    assert row["completion_code"] == code and row["flags"] == "faster than its clips play"


def admin() -> dict[str, str]:
    return {"Authorization": f"Bearer {TOKEN}"}


def test_codes_are_per_participant_and_listed_with_the_panel_ids(client, capsys, monkeypatch):
    codes = []
    for _ in range(2):  # assign-test fixes no code: one per participant
        state = started(client, "assign-test")
        answer_all(client, state)
        codes.append(finish(client, state).json()["completion_code"])
    assert codes[0] != codes[1] and all(re.fullmatch(r"[0-9A-F]{12}", code) for code in codes)
    people = [pid(), pid()]
    for person, session_id in zip(people, ["se1", "se2"], strict=True):
        state = started(
            client, "prolific-test", prolific=person, STUDY_ID="st1", SESSION_ID=session_id
        )
        answer_all(client, state)
        backdate(client, state, minutes=1)
        assert finish(client, state).status_code == 200
    worker = started(
        client,
        "mturk-test",
        workerId="A1W7",
        assignmentId="A9",
        hitId="H3",
        turkSubmitTo="https://panel.test",
    )
    answer_all(client, worker)
    backdate(client, worker, minutes=1)
    assert finish(client, worker).status_code == 200
    # The export: the code, when it was completed, and the panel's ids on every row.
    with client.app.state.db.sessions() as session:
        columns, rows = export_rows(session, "prolific-test")
    assert columns[-3:] == ["PROLIFIC_PID", "STUDY_ID", "SESSION_ID"]
    assert {"completion_code", "completed_at", "session_s", "min_session_s"} <= set(columns)
    assert {(r["PROLIFIC_PID"], r["SESSION_ID"], r["completion_code"]) for r in rows} == {
        (people[0], "se1", "C0MPL3TE"),
        (people[1], "se2", "C0MPL3TE"),
    }
    assert all(r["completed_at"].endswith("Z") and r["session_s"] >= 60 for r in rows)
    # `perceptlab codes SLUG`, to paste into the panel's approval page.
    from perceptlab.server.cli import main
    from perceptlab.server.config import get_settings

    monkeypatch.setenv("DATABASE_URL", str(client.app.state.settings.database_url))
    get_settings.cache_clear()
    assert main(["codes", "prolific-test"]) == 0
    lines = capsys.readouterr().out.splitlines()
    header = lines[0].split("\t")
    assert header == [
        "participant",
        "panel_id",
        "completion_code",
        "completed_at",
        "session_s",
        "min_session_s",
        "flags",
        "STUDY_ID",
        "SESSION_ID",
    ]
    listed = [dict(zip(header, line.split("\t"), strict=True)) for line in lines[1:]]
    assert [(r["panel_id"], r["completion_code"], r["SESSION_ID"]) for r in listed] == [
        (people[0], "C0MPL3TE", "se1"),
        (people[1], "C0MPL3TE", "se2"),
    ]
    assert main(["codes", "mturk-test", "--format", "json"]) == 0
    [row] = json.loads(capsys.readouterr().out)["rows"]
    assert (row["panel_id"], row["assignmentId"], row["hitId"]) == ("A1W7", "A9", "H3")
    assert "turkSubmitTo" not in row
    assert main(["codes", "no-such-study"]) == 1
    assert main(["export", "prolific-test", "--columns"]) == 0
    documented = dict(line.split(None, 1) for line in capsys.readouterr().out.splitlines())
    assert documented["PROLIFIC_PID"] == "the panel's URL parameter of this name"
    assert documented["profile"] == "the trial's level of this factor"
    assert documented["completed_at"].startswith("when the session was completed")
    # The dashboard lists them too.
    page = client.get("/admin", headers=admin()).text
    assert people[0] in page and "A9" in page and codes[0] in page


@pytest.fixture(params=["sqlite", "postgresql"])
def unmigrated_url(request, tmp_path):
    """An empty database of each kind, before any migration."""
    if request.param == "sqlite":
        yield f"sqlite:///{tmp_path / 'old.db'}"
        return
    from helpers.postgres import fresh_postgres

    url, drop = fresh_postgres(request.getfixturevalue("postgres_server"))
    yield url
    drop()


def test_the_migration_gives_earlier_panel_ids_their_prefix(unmigrated_url):
    """Sessions stored before revision 0006 kept the raw panel id as client_id: after it the
    returning panel member is recognised as `prolific:<PID>`; a link design's ids are left."""
    from datetime import UTC, datetime

    import sqlalchemy as sa
    from perceptlab.server.store.db import make_engine
    from perceptlab.server.store.migrate import upgrade

    upgrade(unmigrated_url, "0005")
    engine = make_engine(unmigrated_url)
    now = datetime.now(UTC)
    meta = sa.MetaData()
    experiments = sa.Table("experiments", meta, autoload_with=engine)
    versions = sa.Table("experiment_versions", meta, autoload_with=engine)
    people = sa.Table("participants", meta, autoload_with=engine)
    with engine.begin() as connection:
        for number, recruitment in ((1, "prolific"), (2, "link")):
            connection.execute(
                experiments.insert().values(id=number, slug=f"s{number}", created_at=now)
            )
            connection.execute(
                versions.insert().values(
                    id=number,
                    experiment_id=number,
                    number=1,
                    sha256="x" * 64,
                    title="t",
                    text="",
                    design={"recruitment": recruitment},
                    created_at=now,
                )
            )
            connection.execute(
                people.insert().values(
                    version_id=number,
                    token=f"token-{number}",
                    client_id=f"P-{number}",
                    seed=1,
                    between={},
                    user_agent="",
                    panel={},
                    device="",
                    started_at=now,
                )
            )
    engine.dispose()
    upgrade(unmigrated_url)
    engine = make_engine(unmigrated_url)
    with engine.connect() as connection:
        rows = connection.execute(
            sa.text("select client_id, browser_id, pilot from participants order by id")
        ).all()
    engine.dispose()
    assert [tuple(row) for row in rows] == [("prolific:P-1", "", False), ("P-2", "", False)]
