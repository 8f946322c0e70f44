"""Simulated observers of the demo's choice design (experiments/blink-duration-2afc.yaml)
running its staircases without a server, as the bots' model answers them; `small_demo`, that
design as the bots' tests serve it."""

from __future__ import annotations

import random
from pathlib import Path

from perceptlab.analysis import Staircase
from perceptlab.server.design.loading import load_design
from perceptlab.server.planning.simulated_choices import ChoiceModel, Sight

from helpers.paths import EXPERIMENTS

DEMO = EXPERIMENTS / "blink-duration-2afc.yaml"
SMALL_CLIPS = [  # the demo's clips: what it publishes -> what the bots' tests render
    ("dir: ../stimuli/clips/blink-duration-2afc", "dir: clips"),
    ("width: 320", "width: 64"),
    ("height: 240", "height: 48"),
]


def demo():
    return load_design(DEMO, check_files=False).design


def small_demo(folder: Path) -> Path:
    """The demo's design file written into `folder` (created), its clips rendered on demand
    into folder/clips at 64 x 48 rather than its published 320 x 240, so that the server's
    rendering keeps up with the bots: the file."""
    text = DEMO.read_text()
    for published, small in SMALL_CLIPS:
        assert published in text, f"the demo's clips no longer say {published!r}"
        text = text.replace(published, small)
    folder.mkdir(parents=True, exist_ok=True)
    design_file = folder / DEMO.name
    design_file.write_text(text)
    return design_file


def run_staircases(design, model: ChoiceModel, rng: random.Random) -> tuple[float, list[dict]]:
    """One participant's four interleaved staircases, answered through the bot's sight of
    each trial (order drawn at random as the server does): their offset, and export rows."""
    offset = model.participant(rng)
    stairs = {
        p.name: (
            p,
            Staircase(
                grid=p.grid.values,
                start=p.start,
                up=p.up,
                down=p.down,
                steps=p.steps,
                stop_reversals=p.stop.reversals,
                stop_trials=p.stop.trials,
            ),
        )
        for p in design.adaptive.procedures
    }
    rows = []
    while running := [name for name, (_, s) in stairs.items() if s.value is not None]:
        procedure, stair = stairs[rng.choice(running)]
        x, order = stair.value, rng.choice(("ab", "ba"))
        yes_first = 1 if procedure.yes_when == procedure.alternatives[0].name else 2
        sight = Sight(procedure, x, yes_first if order == "ab" else 3 - yes_first)
        yes = model.choose(sight, offset, rng) == sight.yes_position
        stair.update(yes)
        rows.append({"procedure": procedure.name, **procedure.levels, "x": x, "yes": int(yes)})
    return offset, rows
