"""Running a participant's adaptive procedures: the next choice trial from the answers so far.

The procedures' state is never stored: it is rebuilt from the participant's stored answers each
time (the procedures in `perceptlab.analysis` are deterministic), so a resumed session, another
server instance and the export all see the same procedure.

A procedure's trial is created when the answer before it is stored, in the same transaction
(`responses.py`), so an answer is never stored without its follow-up decided; the first one when
the session starts (`start_procedures`). Only one adaptive trial is ever unanswered. Once every
procedure has stopped no trial follows, and the session can complete.
"""

from __future__ import annotations

import random
from dataclasses import dataclass
from typing import Protocol

from perceptlab.analysis import QuestPlus, Staircase
from perceptlab.server.design.adaptive import alternative_make, clip_file
from perceptlab.server.design.choice import Procedure
from perceptlab.server.design.pairs import ORDERS
from perceptlab.server.design.schedule import chosen_and_unchosen, shown_alternatives
from perceptlab.server.design.schema import Design
from perceptlab.server.store.models import Participant, Response, Trial
from sqlalchemy import select
from sqlalchemy.orm import Session


@dataclass(frozen=True)
class ClipOrder:
    """A clip a trial plays or may play: its file (relative to the design's clip folder) and
    the make parameters it is rendered from."""

    file: str
    make: dict


class ClipService(Protocol):
    """The clips of adaptive trials as the server has them (`adaptive_clips.AdaptiveClips`)."""

    def order(self, design: Design, clips: list[ClipOrder], ahead: list[ClipOrder]) -> None:
        """A trial was created: render its clips, and ahead those the next one may play."""

    def seconds(self, design: Design, file: str) -> float | None:
        """How long the clip plays (None if unknown)."""


@dataclass
class Track:
    """One procedure of a participant, replayed from their answers."""

    procedure: Procedure
    method: Staircase | QuestPlus
    trials: int = 0  # its trials created so far (answered or not)

    @property
    def value(self) -> float | None:
        return self.method.value


@dataclass
class Progress:
    """A participant's procedures as their stored trials leave them."""

    tracks: dict[str, Track]
    pending: Trial | None  # the adaptive trial created but not answered yet
    last: str | None  # the procedure of the last adaptive trial
    block: int  # the block adaptive trials are in: the one after the scheduled trials'
    scheduled: int  # the trials scheduled at the start (practice, fixed pairs)
    count: int  # every trial created so far: the next one's index

    def max_trials(self, design: Design) -> int:
        """The most trials the session can have: its scheduled ones and every procedure's
        trial limit."""
        return self.scheduled + design.adaptive.max_trials

    @property
    def running(self) -> list[Track]:
        return [track for track in self.tracks.values() if track.value is not None]


@dataclass(frozen=True)
class Created:
    """A new adaptive trial, the clips it plays and those the trial after it may play."""

    trial: Trial
    clips: list[ClipOrder]
    ahead: list[ClipOrder]


def method_of(procedure: Procedure) -> Staircase | QuestPlus:
    """The procedure as the analysis library runs it, before any answer."""
    grid = procedure.grid.values
    if procedure.method == "staircase":
        return Staircase(
            grid=grid,
            start=procedure.start,
            up=procedure.up,
            down=procedure.down,
            steps=procedure.steps,
            stop_reversals=procedure.stop.reversals,
            stop_trials=procedure.stop.trials,
        )
    function = procedure.function
    return QuestPlus(
        grid=grid,
        thresholds=procedure.thresholds.values,
        slopes=procedure.slopes,
        function=function.type,
        guess=function.guess,
        lapse=function.lapse,
        stop_trials=procedure.stop.trials,
        stop_sd=procedure.stop.sd,
    )


def chosen_alternative(trial: Trial, value: float) -> str:
    """The name of the alternative chosen by answering `value` (1: the one shown first)."""
    return chosen_and_unchosen(trial, value)[0]["name"]


def is_yes(procedure: Procedure, trial: Trial, value: float) -> bool:
    """Whether the answer counts as yes for the procedure: its `yes_when` alternative chosen."""
    return chosen_alternative(trial, value) == procedure.yes_when


def progress(session: Session, participant: Participant, design: Design) -> Progress:
    """Replay the participant's answered adaptive trials through their procedures (one query
    of the participant's trials and answers)."""
    tracks = {p.name: Track(p, method_of(p)) for p in design.adaptive.procedures}
    rows = session.execute(
        select(Trial, Response.value)
        .outerjoin(Response, Response.trial_id == Trial.id)
        .where(Trial.participant_id == participant.id)
        .order_by(Trial.index)
    ).all()
    pending, last = None, None
    scheduled = [trial for trial, _ in rows if trial.procedure is None]
    for trial, value in rows:
        if trial.procedure is None:
            continue
        track = tracks[trial.procedure]
        track.trials += 1
        last = trial.procedure
        if value is None:
            pending = trial
            continue
        yes = is_yes(track.procedure, trial, value)
        if isinstance(track.method, Staircase):
            track.method.update(yes)
        else:
            track.method.update(trial.x, yes)
    block = max((trial.block for trial in scheduled), default=0) + 1
    return Progress(tracks, pending, last, block, len(scheduled), len(rows))


def start_procedures(
    session: Session, participant: Participant, design: Design, index: int
) -> None:
    """Create the first adaptive trial of a new participant at `index` (after the scheduled
    trials); nothing for a design without `adaptive`."""
    if design.adaptive is None:
        return
    next_trial(session, participant, design)  # at `index`: the trials so far are 0..index-1


def next_trial(session: Session, participant: Participant, design: Design) -> Created | None:
    """Add the participant's next adaptive trial after their last one (flushed, not committed);
    None if one is still unanswered or every procedure has stopped."""
    state = progress(session, participant, design)
    if state.pending is not None or not state.running:
        return None
    index = state.count  # trials are numbered 0..n-1
    track = _pick(state, design, participant.seed, index)
    x = track.value
    order = trial_order(participant.seed, track.procedure.name, track.trials)
    alternatives = [
        {"name": alternative.name, "file": clip.file, "stimulus": None, "make": clip.make}
        for alternative, clip in zip(
            track.procedure.alternatives, clip_orders(track.procedure, x, design), strict=True
        )
    ]
    trial = Trial(
        participant_id=participant.id,
        index=index,
        block=state.block,
        stimulus=track.procedure.name,
        levels=dict(track.procedure.levels),
        practice=False,
        catch=False,
        alternatives=alternatives,
        order=order,
        procedure=track.procedure.name,
        x=x,
    )
    session.add(trial)
    session.flush()
    return Created(trial, trial_clips(trial), _ahead(state, track, design))


def trial_order(seed: int, procedure: str, number: int) -> str:
    """Which alternative the procedure's trial `number` (from 0) shows first: its trials go in
    twos, one "ab" and one "ba" in an order drawn from the seed, so each procedure shows its
    alternatives first equally often (one more of either when its trial count is odd)."""
    swap = random.Random(f"{seed}:order:{procedure}:{number // 2}").random() < 0.5
    pair = ORDERS[::-1] if swap else ORDERS
    return pair[number % 2]


def _pick(state: Progress, design: Design, seed: int, index: int) -> Track:
    running = state.running
    if design.adaptive.interleave == "random":
        return random.Random(f"{seed}:interleave:{index}").choice(running)
    names = [procedure.name for procedure in design.adaptive.procedures]
    after = names.index(state.last) + 1 if state.last is not None else 0
    turn = names[after:] + names[:after]  # in turn, from the one after the last
    return next(state.tracks[name] for name in turn if state.tracks[name].value is not None)


def clip_orders(procedure: Procedure, x: float, design: Design) -> list[ClipOrder]:
    """The two clips of the procedure's trial at `x`."""
    orders = []
    for alternative in procedure.alternatives:
        make = alternative_make(procedure, alternative, x)
        orders.append(ClipOrder(clip_file(make, design.clips), make))
    return orders


def start_clips(design: Design) -> list[ClipOrder]:
    """The clips of every procedure's first trial: rendered ahead when the design is loaded, so
    the first trials of new sessions are ready."""
    if design.adaptive is None:
        return []
    starts = [(procedure, method_of(procedure).value) for procedure in design.adaptive.procedures]
    return [clip for p, x in starts if x is not None for clip in clip_orders(p, x, design)]


@dataclass(frozen=True)
class Pending:
    """The participant's unanswered adaptive trial: its clips in the order shown, and those
    the trial after it may play."""

    index: int
    shown: list[ClipOrder]
    ahead: list[ClipOrder]


def pending(state: Progress, design: Design) -> Pending | None:
    """The participant's unanswered adaptive trial (None if there is none)."""
    trial = state.pending
    if trial is None:
        return None
    shown = [ClipOrder(a["file"], a["make"]) for a in shown_alternatives(trial)]
    return Pending(trial.index, shown, _ahead(state, state.tracks[trial.procedure], design))


def trial_clips(trial: Trial) -> list[ClipOrder]:
    return [ClipOrder(a["file"], a["make"]) for a in trial.alternatives]


def _ahead(state: Progress, track: Track, design: Design) -> list[ClipOrder]:
    """What the trial after `track`'s unanswered one may play: `track` at each value the
    answer can move it to, any other running procedure at its current value."""
    ahead = [c for v in track.method.candidates for c in clip_orders(track.procedure, v, design)]
    for other in state.running:
        if other is not track:
            ahead += clip_orders(other.procedure, other.value, design)
    return ahead
