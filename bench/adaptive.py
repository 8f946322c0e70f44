"""Time the adaptive procedures as the server uses them: rebuilt from a participant's stored
answers on every request, then asked for the next value and its candidates.

Run: ``python bench/adaptive.py [--repeats 200] [--trials 40]``. It prints the median and the
95th percentile, in ms, of

- one QUEST+ update plus the selection of the next x (25 thresholds x 8 slopes, 20 stimulus
  values: the goal is well under 10 ms), and of its ``candidates`` (two look-ahead selections);
- rebuilding a QUEST+ and a staircase from ``--trials`` stored answers (``from_history``);
- ``threshold_estimates`` of 20 simulated participants x 2 procedures x ``--trials`` trials
  with 1000 bootstrap resamples per row.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from perceptlab.analysis import (  # noqa: E402
    QuestPlus,
    Staircase,
    simulate_observer,
    threshold_estimates,
)

QUEST = dict(
    grid=np.linspace(7, 13, 20),
    thresholds=np.linspace(7, 13, 25),
    slopes=[0.25, 0.5, 1, 1.5, 2, 3, 4, 8],
    lapse=0.02,
)
STAIR = dict(grid=np.round(np.arange(7, 13.01, 0.25), 4), start=12, down=2, steps=[1, 0.5])


def timed(fn, repeats: int) -> tuple[float, float]:
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append((time.perf_counter() - start) * 1000)
    times.sort()
    return statistics.median(times), times[min(len(times) - 1, round(0.95 * len(times)))]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=200)
    parser.add_argument("--trials", type=int, default=40)
    args = parser.parse_args()
    rng = np.random.default_rng(0)
    quest = QuestPlus(**QUEST)
    history = simulate_observer(QuestPlus(**QUEST, stop_trials=args.trials), 9.6, 1.5, rng=rng)
    stair = simulate_observer(Staircase(**STAIR, stop_trials=args.trials), 9.6, 1.5, rng=rng)

    def one_update() -> None:
        quest.update(quest.value, bool(rng.random() < 0.6))

    rows = [
        ("QUEST+ update + next x", timed(one_update, args.repeats)),
        ("QUEST+ candidates", timed(lambda: quest.candidates, args.repeats)),
        (
            f"QUEST+ from_history ({args.trials} trials)",
            timed(lambda: QuestPlus.from_history(history, **QUEST).candidates, args.repeats),
        ),
        (
            f"staircase from_history ({args.trials} trials)",
            timed(lambda: Staircase.from_history(stair, **STAIR).candidates, args.repeats),
        ),
    ]
    data = []
    for p in range(20):
        for name, proc in (
            ("quest", QuestPlus(**QUEST, stop_trials=args.trials)),
            ("stair", Staircase(**STAIR, stop_trials=args.trials)),
        ):
            h = simulate_observer(proc, 9.6, 1.5, lapse=0.02, rng=[p, len(name)])
            data += [{"participant": p, "procedure": name, "x": x, "yes": y} for x, y in h]
    frame = pd.DataFrame(data)
    rows.append(
        (
            "threshold_estimates (40 rows, 1000 resamples)",
            timed(lambda: threshold_estimates(frame, lapse=0.02), max(3, args.repeats // 50)),
        )
    )
    for label, (median, p95) in rows:
        print(f"{label:48s} median {median:9.3f} ms   p95 {p95:9.3f} ms")


if __name__ == "__main__":
    main()
