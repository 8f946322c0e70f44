"""Simulated studies stored as the server stores them, for the replication bundle's tests
(tests/server/data/test_bundle.py, test_bundle_r.py) and the methods text's
(tests/server/data/test_methods.py).

:func:`stored_study` puts simulated participants of a design from experiments/ into a database:
a version, participants with their scheduled trials and responses (the design's `simulate:`
ratings, or an effect of the first within factor, each participant's own mean and noise; a
fixed pair's first alternative chosen more often), the adaptive procedures' trials answered by
the bots' observer model, sessions of 10 to 16 minutes, and after them participants the
analysis leaves out: by default three, one who never finished, one the experimenter excluded,
one who rated a clip before its end (the methods text's tests leave out only the first).
"""

from __future__ import annotations

import dataclasses
import random
import uuid
from datetime import UTC, datetime, timedelta
from pathlib import Path

from perceptlab.server.catalog.clips import ClipLibrary, design_files
from perceptlab.server.catalog.pins import pin
from perceptlab.server.catalog.registry import _find_or_create_version
from perceptlab.server.data.bundle import collect
from perceptlab.server.design.loading import load_design
from perceptlab.server.design.schedule import between_cells, schedule
from perceptlab.server.planning.simulated_choices import ChoiceModel
from perceptlab.server.planning.simulated_ratings import RatingModel, on_scale
from perceptlab.server.store.db import make_engine, make_sessionmaker
from perceptlab.server.store.migrate import upgrade
from perceptlab.server.store.models import Decision, Participant, Response, Trial

from helpers.observers import run_staircases
from helpers.paths import EXPERIMENTS

PANEL_ID = "PANELID"  # every simulated participant's client_id starts with it
LEFT_OUT = ("unfinished", "excluded", "unplayed")  # whom the analysis leaves out, and why
START = datetime(2026, 12, 1, 9, 0, tzinfo=UTC)


def _rating(design, model, levels, offset, rng):
    """The design's `simulate:` model's rating; without one, the scale's middle, a fifth of
    the scale more at the first within factor's first level (an effect for the analysis to
    find), the participant's own offset (participants differ, as real ones do) and noise, on
    the scale."""
    if model is not None:
        return model.rating(levels, offset, rng)
    low, high = design.first_scale.bounds
    mean = (low + high) / 2
    if design.within and levels.get(design.within[0].name) == design.within[0].levels[0]:
        mean += (high - low) / 5
    return on_scale(design, mean + offset + rng.gauss(0, (high - low) / 5))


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
    url: str,
    name,
    participants: int | None = None,
    seed: int = 1,
    clips: Path | None = None,
    left_out: tuple[str, ...] = LEFT_OUT,
) -> str:
    """A database at `url` holding simulated participants of experiments/NAME.yaml (or of the
    design file `name`, a Path); its slug. With `clips`, a folder where a small file stands
    for each clip, pinned by its real digest; without, made-up digests are pinned. After the
    `participants` (default: the design's target) come one of each of `left_out`, in its
    order: "unfinished" never completed, "excluded" was excluded by the experimenter,
    "unplayed" rated the last clip before its end."""
    unknown = set(left_out) - set(LEFT_OUT)
    assert not unknown, f"left_out: not one of {LEFT_OUT}: {sorted(unknown)}"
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
        version_id, _, _ = _find_or_create_version(session, loaded, digests)
        for number in range(count + len(left_out)):
            role = left_out[number - count] if number >= count else "analysed"
            started = START + timedelta(hours=number)
            duration = timedelta(minutes=10 + number % 7)  # a median and a mean that differ
            person = Participant(
                version_id=version_id,
                token=uuid.uuid4().hex,
                client_id=f"{PANEL_ID}{number:04d}",
                seed=seed * 1000 + number,
                between=cells[number % len(cells)],
                started_at=started,
                completed_at=None if role == "unfinished" else started + duration,
            )
            session.add(person)
            session.flush()
            if design.adaptive is not None:
                answered = _staircase_trials(design, person, rng)
            else:
                answered = _scheduled_trials(design, person, ratings, rng)
            _respond(session, person, answered, unplayed=role == "unplayed")
            if role == "excluded":
                session.add(Decision(participant_id=person.id, decision="exclude",
                                     reason="reported a broken screen"))  # fmt: skip
    engine.dispose()
    return design.slug


def bundle_of(url: str, slug: str, **options):
    with make_sessionmaker(make_engine(url))() as session:
        return collect(session, slug, **options)
