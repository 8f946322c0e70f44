"""The replication bundle (`perceptlab bundle SLUG -o DIR`, `server/data/bundle.py`): its files,
the Psych-DS rules, the panel's ids left out, the clip manifest, the lock, the zip.

:func:`stored_study` puts simulated participants of a design from experiments/ into a database
as the server stores them (a version, participants with their scheduled trials and responses,
the adaptive procedures' trials answered by the bots' observer model), plus one participant who
never finished, one the experimenter excluded and one who rated a clip before its end, so that
the exclusions are in the bundle;
test_bundle_r.py runs the bundle's analysis.R on such studies.
"""

from __future__ import annotations

import csv
import dataclasses
import io
import json
import random
import subprocess
import sys
import uuid
import zipfile
from datetime import UTC, datetime, timedelta
from pathlib import Path

import pytest
from helpers.observers import run_staircases
from helpers.paths import EXPERIMENTS
from helpers.psychds import psychds_problems
from perceptlab.server.catalog.clips import ClipLibrary, design_files
from perceptlab.server.catalog.pins import pin
from perceptlab.server.catalog.registry import _find_or_create_version
from perceptlab.server.data.bundle import collect, files, write_bundle
from perceptlab.server.design.loading import load_design
from perceptlab.server.design.schedule import between_cells, schedule
from perceptlab.server.planning.simulated_choices import ChoiceModel
from perceptlab.server.planning.simulated_ratings import RatingModel, on_scale
from perceptlab.server.store.db import make_engine, make_sessionmaker
from perceptlab.server.store.migrate import upgrade
from perceptlab.server.store.models import Decision, Participant, Response, Trial

PANEL_ID = "PANELID"  # every simulated participant's client_id starts with it
START = datetime(2026, 12, 1, 9, 0, tzinfo=UTC)


def _rating(design, model, levels, offset, rng):
    """The design's `simulate:` model's rating; without one, the participant's own mean (the
    offset: participants differ, as real ones do) plus noise, on the scale."""
    if model is not None:
        return model.rating(levels, offset, rng)
    low, high = design.first_scale.bounds
    return on_scale(design, (low + high) / 2 + offset + rng.gauss(0, (high - low) / 5))


def _offset(design, model, rng):
    if model is not None:
        return model.participant(rng)
    low, high = design.first_scale.bounds
    return rng.gauss(0, (high - low) / 10)


def _respond(session, participant, answered: list[tuple[Trial, float]], unplayed=False) -> None:
    """Store the trials, then a response to each (one flush: ids for all of them at once);
    `unplayed`: the last one rated before its clip had played to its end."""
    session.add_all([trial for trial, _ in answered])
    session.flush()
    at = participant.started_at
    for trial, value in answered:
        at += timedelta(seconds=5)
        session.add(
            Response(
                trial_id=trial.id,
                participant_id=participant.id,
                idempotency_key=uuid.uuid4().hex,
                value=value,
                rt_ms=900.0,
                plays=1,
                shown_at=at,
                # the clip played to its end: the rating was enabled
                rating_enabled_at=None
                if unplayed and trial is answered[-1][0]
                else at + timedelta(seconds=1),
                responded_at=at + timedelta(seconds=2),
                received_at=at + timedelta(seconds=2),
            )
        )


def _staircase_trials(design, person, rng) -> list[tuple[Trial, float]]:
    """A participant's interleaved staircases, answered by the bots' observer model."""
    _, rows = run_staircases(design, ChoiceModel.of(design), rng)
    procedures = {p.name: p for p in design.adaptive.procedures}
    answered = []
    for index, row in enumerate(rows):
        procedure = procedures[row["procedure"]]
        order = rng.choice(("ab", "ba"))
        alternatives = [{"name": a.name, "file": "", "stimulus": None, "make": {}}
                        for a in procedure.alternatives]  # fmt: skip
        yes_first = (order == "ab") == (procedure.yes_when == alternatives[0]["name"])
        trial = Trial(participant_id=person.id, index=index, block=1, stimulus=procedure.name,
                      levels=dict(procedure.levels), practice=False, catch=False,
                      alternatives=alternatives, order=order, procedure=procedure.name,
                      x=row["x"])  # fmt: skip
        answered.append((trial, 1 if bool(row["yes"]) == yes_first else 2))
    return answered


def _scheduled_trials(design, person, ratings, rng) -> list[tuple[Trial, float]]:
    """A participant's scheduled trials: rated (see `_rating`), or a pair's clip chosen, the
    design's first alternative (a) more often than the other."""
    offset = _offset(design, ratings, rng) if design.trial != "choice" else 0.0
    answered = []
    for planned in schedule(design, person.seed, person.between):
        trial = Trial(participant_id=person.id, index=planned.index, block=planned.block,
                      stimulus=planned.stimulus, levels=dict(planned.levels),
                      practice=planned.practice, catch=False,
                      alternatives=list(planned.alternatives) if planned.alternatives else None,
                      order=planned.order)  # fmt: skip
        if planned.alternatives is None:
            value = _rating(design, ratings, planned.levels, offset, rng)
        else:
            a_chosen = rng.random() < 0.65
            value = 1 if a_chosen == (planned.order == "ab") else 2
        answered.append((trial, value))
    return answered


def stored_study(
    url: str, name, participants: int | None = None, seed: int = 1, clips: Path | None = None
) -> str:
    """A database at `url` holding simulated participants of experiments/NAME.yaml (or of the
    design file `name`, a Path); its slug. With `clips`, a folder where a small file stands
    for each clip, pinned by its real digest; without, made-up digests are pinned."""
    path = name if isinstance(name, Path) else EXPERIMENTS / f"{name}.yaml"
    loaded = load_design(path, check_files=False)
    design = loaded.design
    if clips is not None:
        for stimulus in design.every_stimulus:
            (clips / stimulus.file).parent.mkdir(parents=True, exist_ok=True)
            (clips / stimulus.file).write_bytes(f"the clip {stimulus.id}".encode())
        loaded = dataclasses.replace(loaded, clip_dir=clips)
    upgrade(url)
    engine = make_engine(url)
    rng = random.Random(seed)
    count = design.target_participants if participants is None else participants
    rated = design.trial != "choice" and design.simulate is not None
    ratings = RatingModel.of(design) if rated else None
    cells = between_cells(design)
    with make_sessionmaker(engine)() as session, session.begin():
        digests = {stimulus.file: f"{i:032x}" for i, stimulus in enumerate(design.every_stimulus)}
        if clips is not None:
            digests = pin(ClipLibrary(clips), design_files(design))
        version_id, _ = _find_or_create_version(session, loaded, digests)
        for number in range(count + 3):  # the last three: unfinished, excluded, unplayed
            started = START + timedelta(hours=number)
            person = Participant(
                version_id=version_id,
                token=uuid.uuid4().hex,
                client_id=f"{PANEL_ID}{number:04d}",
                seed=seed * 1000 + number,
                between=cells[number % len(cells)],
                started_at=started,
                completed_at=None if number == count else started + timedelta(minutes=20),
            )
            session.add(person)
            session.flush()
            if design.adaptive is not None:
                answered = _staircase_trials(design, person, rng)
            else:
                answered = _scheduled_trials(design, person, ratings, rng)
            _respond(session, person, answered, unplayed=number == count + 2)
            if number == count + 1:
                session.add(Decision(participant_id=person.id, decision="exclude",
                                     reason="reported a broken screen"))  # fmt: skip
    engine.dispose()
    return design.slug


def bundle_of(url: str, slug: str, **options):
    with make_sessionmaker(make_engine(url))() as session:
        return collect(session, slug, **options)


@pytest.fixture(scope="module")
def demo(tmp_path_factory):
    """The demo's bundle, as a folder, from 8 simulated participants (and three left out)."""
    root = tmp_path_factory.mktemp("bundle")
    url = f"sqlite:///{root / 'data.db'}"
    slug = stored_study(url, "demo", participants=8)
    return url, slug, write_bundle(bundle_of(url, slug), root / "bundle")


def test_the_bundle_is_a_psych_ds_dataset_with_its_materials(demo):
    _, _, out = demo
    assert psychds_problems(out) == []
    for path in ("README.md", "materials/design-v1.yaml", "materials/clips.csv",
                 "preregistration/lock.json", "analysis/exclusions.csv", "analysis/report.html",
                 "analysis/numbers.tsv", "analysis/analysis.R",
                 "analysis/results.json"):  # fmt: skip
        assert (out / path).is_file(), path
    stored = (out / "materials/design-v1.yaml").read_text()  # the YAML, then the stimulus CSV
    assert stored.startswith((EXPERIMENTS / "demo.yaml").read_text())
    assert (EXPERIMENTS / "demo.csv").read_text() in stored
    readme = (out / "README.md").read_text()
    assert "Rscript analysis/analysis.R" in readme and "afex 1.2.1" in readme


def test_the_exclusions_say_who_was_left_out_and_why(demo):
    _, _, out = demo
    rows = list(csv.DictReader(io.StringIO((out / "analysis/exclusions.csv").read_text())))
    assert [row["reason"] for row in rows] == [
        "session not completed",
        "excluded by the experimenter: reported a broken screen",
        "rated a clip that had not played to its end",
    ]
    result = json.loads((out / "analysis/results.json").read_text())
    assert result["meta"]["n_participants"] == 8  # the report analysed the others


def test_no_panel_id_is_in_the_bundle_unless_asked_for(demo, tmp_path):
    url, slug, out = demo
    for path in out.rglob("*"):
        if path.is_file():
            assert PANEL_ID.encode() not in path.read_bytes(), path
    kept = files(bundle_of(url, slug, with_panel_ids=True))
    responses = next(v for k, v in kept.items() if "responses" in k)
    assert b"client_id" in responses and PANEL_ID.encode() in responses


def test_the_clip_manifest_lists_each_versions_pinned_hashes(demo):
    _, _, out = demo
    rows = list(csv.DictReader(io.StringIO((out / "materials/clips.csv").read_text())))
    design = load_design(EXPERIMENTS / "demo.yaml", check_files=False).design
    assert len(rows) == len({s.file for s in design.every_stimulus})
    first = rows[0]
    assert first["version"] == "1" and len(first["sha256_128"]) == 32
    assert first["published_name"] == first["sha256_128"] + ".mp4"


def test_the_lock_file_says_whether_the_analysis_follows_it(demo, tmp_path):
    url, slug, out = demo
    assert json.loads((out / "preregistration/lock.json").read_text())["lock"] is None
    from perceptlab.server.planning.lock import lock

    with make_sessionmaker(make_engine(url))() as session:
        entry = lock(session, slug)
    locked = json.loads(files(bundle_of(url, slug))["preregistration/lock.json"])
    assert locked["lock"]["sha256"] == entry.sha256
    assert locked["follows_lock"]["matches"] is True


@pytest.mark.slow  # a command in a subprocess
def test_the_command_writes_a_zip(demo, tmp_path):
    url, slug, _ = demo
    target = tmp_path / "demo-bundle.zip"
    env = {"DATABASE_URL": url, "PATH": "/usr/bin:/bin"}
    done = subprocess.run(
        [sys.executable, "-m", "perceptlab", "bundle", slug, "-o", str(target)],
        capture_output=True, text=True, env=env, check=False,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    with zipfile.ZipFile(target) as archive:
        names = set(archive.namelist())
    assert "demo-bundle/analysis/analysis.R" in names
    assert "demo-bundle/dataset_description.json" in names


def test_the_clips_come_along_under_their_published_names_when_asked(tmp_path):
    url = f"sqlite:///{tmp_path / 'data.db'}"
    slug = stored_study(url, "demo", participants=2, clips=tmp_path / "clips")
    out = write_bundle(bundle_of(url, slug, with_clips=True), tmp_path / "demo-bundle.zip")
    with zipfile.ZipFile(out) as archive:
        names = set(archive.namelist())
        manifest = archive.read("demo-bundle/materials/clips.csv").decode()
        rows = list(csv.DictReader(io.StringIO(manifest)))
        assert rows and {row["in_bundle"] for row in rows} == {"true"}
        for row in rows:  # each clip's bytes, under its published name
            stimulus = row["stimuli"].split()[0]
            shipped = archive.read(f"demo-bundle/clips/{row['published_name']}")
            assert shipped == f"the clip {stimulus}".encode()
    assert "demo-bundle/analysis/analysis.R" in names


def test_an_experiment_without_responses_yet_is_bundled_without_a_report(tmp_path):
    url = f"sqlite:///{tmp_path / 'data.db'}"
    slug = stored_study(url, "demo", participants=0)  # only the three left out
    made = files(bundle_of(url, slug))
    assert "analysis/analysis.R" not in made and "analysis/report.html" not in made
    assert b"no responses to analyse yet" in made["analysis/NOT-ANALYSED.txt"]
    assert b"The report was not made" in made["README.md"]
