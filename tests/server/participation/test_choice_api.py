"""Fixed-pair choice trials (2AFC) through the participant API, on SQLite and PostgreSQL:
two real clips per trial in the order shown, answers 1 or 2, refusals, and the export."""

from __future__ import annotations

import json

import pytest
from helpers.psychds import psychds_problems
from helpers.taking_part import answer, count, start
from perceptlab.server.catalog.clips import MISSING
from perceptlab.server.data.export import describe, export_rows
from perceptlab.server.data.export_choice import CHOICE
from perceptlab.server.data.export_tables import trials_table
from perceptlab.server.data.psychds import write_dataset
from perceptlab.server.participation.state import public_state
from perceptlab.server.store.db import make_engine, make_sessionmaker
from perceptlab.server.store.models import Participant, Response, Trial
from sqlalchemy import select

SLUG = "choice-test"


def stored_trials(settings, token: str) -> list[Trial]:
    with make_sessionmaker(make_engine(settings.database_url))() as session:
        participant = session.scalar(select(Participant).where(Participant.token == token))
        return list(
            session.scalars(
                select(Trial).where(Trial.participant_id == participant.id).order_by(Trial.index)
            )
        )


def clip_name(client, file: str) -> str:
    library = client.app.state.registry.get(SLUG).clips
    return library.name(file)


@pytest.mark.slow
def test_a_choice_session_gives_two_real_clips_per_trial_in_the_order_shown(client, settings):
    state = start(client, SLUG)
    trials = state["trials"]
    assert len(trials) == 1 + 2 * 2  # a practice pair, then 2 pairs in both orders
    stored = stored_trials(settings, state["token"])
    assert [t.stimulus for t in stored[:1]] == ["practice-a~practice-b"]
    assert {t.stimulus for t in stored[1:]} == {"model-9~SL-9", "model-13~SL-13"}
    assert sorted(t.order for t in stored[1:]) == ["ab", "ab", "ba", "ba"]
    for public, trial in zip(trials, stored, strict=True):
        assert set(public) == {"index", "block", "practice", "clip_url", "clip_urls"}
        files = [alternative["file"] for alternative in trial.alternatives]
        if trial.order == "ba":
            files.reverse()
        names = [url.rsplit("/", 1)[1] for url in public["clip_urls"]]
        assert names == [clip_name(client, file) for file in files]
        assert public["clip_url"] == public["clip_urls"][0]
        assert len(set(names)) == 2 and not any(
            t in public["clip_urls"][0] for t in ("SL", "model")
        )
        for url in public["clip_urls"]:
            clip = client.get(url)
            assert clip.status_code == 200 and clip.content[4:8] == b"ftyp"  # a real MP4 file
    assert stored[1].levels == {"duration": stored[1].stimulus.split("~")[0].split("-")[1]}


@pytest.mark.parametrize("value", [3, 0, 1.5, "1", True])
def test_a_choice_answer_other_than_1_or_2_is_refused_and_stores_nothing(client, settings, value):
    state = start(client, SLUG)
    reply = answer(client, state, 0, value=value)
    assert reply.status_code == 422, reply.text
    assert "value" in reply.json()["detail"][0]["loc"]
    assert count(settings, Response) == 0


def check_choice_rows(rows: list[dict], values: dict[int, int]) -> None:
    """first/second follow order, chosen/unchosen follow the value, levels the compared factor."""
    assert [row["trial"] for row in rows] == sorted(values)
    for row in rows:
        a, b = row["stimulus"].split("~")
        assert row["trial_type"] == "choice"
        assert (row["first"], row["second"]) == ((a, b) if row["order"] == "ab" else (b, a))
        assert row["response"] == values[row["trial"]] and isinstance(row["response"], int)
        shown = [row["first"], row["second"]]
        assert row["chosen"] == shown[row["response"] - 1]
        assert row["unchosen"] == shown[2 - row["response"]]
        assert row["procedure"] is None and row["x"] is None and row["yes"] is None
        if row["practice"]:  # practice stimuli have no level of the compared factor
            assert row["chosen_level"] is None and row["unchosen_level"] is None
        else:
            assert row["chosen_level"] == row["chosen"].split("-")[0]
            assert row["unchosen_level"] == row["unchosen"].split("-")[0]
            assert row["profile"] is None  # the factor the pair compares: no shared level
            assert row["duration"] == a.split("-")[1]


def export(settings):
    with make_sessionmaker(make_engine(settings.database_url))() as session:
        return export_rows(session, SLUG)


def test_stored_choices_export_first_second_chosen_by_order_and_value(client, settings):
    """The export of choice responses as stored (a position, 1 or 2), whichever path saved
    them."""
    state = start(client, SLUG)
    trials = stored_trials(settings, state["token"])
    values = {trial.index: 1 + (trial.index * 7 % 3 == 0) for trial in trials}
    with make_sessionmaker(make_engine(settings.database_url))() as session:
        for trial in trials:
            session.add(
                Response(
                    trial_id=trial.id,
                    participant_id=trial.participant_id,
                    idempotency_key=f"key-{trial.index:04d}",
                    value=values[trial.index],
                    rt_ms=700.0,
                    plays=1,
                )
            )
        session.commit()
    columns, rows = export(settings)
    index = columns.index("catch") + 1
    assert columns[index : index + len(CHOICE)] == list(CHOICE)
    assert columns[index + len(CHOICE) : columns.index("response")] == ["profile", "duration"]
    assert set(describe(columns)) == set(columns)
    check_choice_rows(rows, values)
    assert {row["order"] for row in rows if not row["practice"]} == {"ab", "ba"}
    assert {row["response"] for row in rows} == {1, 2}
    with make_sessionmaker(make_engine(settings.database_url))() as session:
        table = trials_table(session, SLUG)
    shown = [(r["first"], r["second"], r["order"]) for r in table.rows]
    assert shown == [(r["first"], r["second"], r["order"]) for r in rows]
    assert "chosen" not in table.columns and table.columns["first"] == CHOICE["first"]


def test_answers_1_or_2_are_saved_on_both_paths_and_exported_consistently(client, settings):
    state = start(client, SLUG)
    values = {}
    for trial in state["trials"]:  # trial 0 by the checked path, the rest by the one statement
        values[trial["index"]] = 2 if trial["index"] % 2 else 1
        reply = answer(client, state, trial["index"], value=values[trial["index"]])
        assert reply.status_code == 200, reply.text
        assert reply.json()["value"] == values[trial["index"]]
    done = client.post(f"/api/participants/{state['token']}/complete")
    assert done.status_code == 200, done.text
    _columns, rows = export(settings)
    check_choice_rows(rows, values)


@pytest.mark.parametrize("value", [3, 1.5, "1"])
def test_a_known_participants_bad_choice_is_refused_too(client, settings, value):
    state = start(client, SLUG)
    assert answer(client, state, 0, value=1).status_code == 200  # now known: the fast path
    reply = answer(client, state, 1, value=value)
    assert reply.status_code == 422, reply.text
    assert "value" in reply.json()["detail"][0]["loc"]
    assert count(settings, Response) == 1


@pytest.mark.slow
def test_a_choice_designs_psych_ds_export_follows_its_rules(client, settings, tmp_path):
    state = start(client, SLUG)
    trials = stored_trials(settings, state["token"])
    with make_sessionmaker(make_engine(settings.database_url))() as session:
        session.add(
            Response(
                trial_id=trials[0].id,
                participant_id=trials[0].participant_id,
                idempotency_key="key-0",
                value=2,
                rt_ms=700.0,
                plays=1,
            )
        )
        session.commit()
        write_dataset(session, SLUG, tmp_path)
    assert psychds_problems(tmp_path) == []
    meta = json.loads((tmp_path / "dataset_description.json").read_text())
    variables = {v["name"]: v for v in meta["variableMeasured"]}
    assert {"first", "chosen", "chosen_level", "order"} <= set(variables)
    assert (variables["response"]["minValue"], variables["response"]["maxValue"]) == (1, 2)
    assert "two-alternative forced choice" in meta["keywords"]
    assert meta["description"].startswith("Choices between two clips")


def test_the_playing_time_counts_both_clips_of_each_trial(client, settings):
    state = start(client, SLUG)
    library = client.app.state.registry.get(SLUG).clips
    trials = stored_trials(settings, state["token"])
    both = sum(library.seconds(a["file"]) for trial in trials for a in trial.alternatives)
    with make_sessionmaker(make_engine(settings.database_url))() as session:
        participant = session.scalar(select(Participant).where(Participant.token == state["token"]))
        assert participant.min_seconds == pytest.approx(both) and both > 0


def test_an_adaptive_trial_whose_clip_is_not_rendered_yet_is_listed_without_failing(
    client, settings
):
    """A trial created as the session goes names clips under adaptive/ that may not exist yet:
    its URLs say `missing` (the route waits for them), and the page state is still given."""
    state = start(client, SLUG)
    [last] = stored_trials(settings, state["token"])[-1:]
    alternatives = [
        {"name": name, "file": f"adaptive/{name}0000000000000.mp4", "stimulus": None, "make": {}}
        for name in ("shorter", "longer")
    ]
    with make_sessionmaker(make_engine(settings.database_url))() as session:
        session.add(
            Trial(
                participant_id=last.participant_id,
                index=last.index + 1,
                block=last.block,
                stimulus="model-up",
                levels={},
                practice=False,
                alternatives=alternatives,
                order="ba",
                procedure="model-up",
                x=9.5,
            )
        )
        session.commit()
        participant = session.scalar(select(Participant).where(Participant.token == state["token"]))
        served = client.app.state.registry.get(SLUG)
        public = public_state(session, participant, served.design, served.clips)
    added = public.trials[-1]
    assert added.index == last.index + 1
    assert added.clip_urls == [f"/e/{SLUG}/clips/{MISSING}"] * 2 == [added.clip_url] * 2
    assert all(MISSING not in url for trial in public.trials[:-1] for url in trial.clip_urls)
