"""Time building the 200 clips of blink-profiles (5 profiles × 4 durations × 5 exemplars ×
2 characters) from scratch, at the design's 30 fps and 320 × 240, with one worker and with every
core, with either renderer.

Run: ``python bench/stimuli.py [--repeats 3] [--render schematic|mesh|both] [--jobs N]
[--no-serial] [--subset N] [--out DIR]``. Each repeat builds every configuration once, in turn
(so all see the same machine load): each renderer with one worker (``jobs=1``, in this process)
and with ``--jobs`` workers (default: every core). It prints each run, the medians, the load
average before and after, and the ratios of the medians in wall-clock and CPU time (this
process plus its workers and their ffmpeg encoders):

- ``N workers / 1 worker`` per renderer: the parallel build's share of the serial build's time
  (the goal on 2 cores: 0.5 or less);
- ``mesh / schematic`` at each worker count (the goal: 3 or less).

``--no-serial`` skips the one-worker runs. ``--subset N`` times every k-th clip only (N of them,
all profiles, durations and both characters still present): ``--subset 40`` for a quick
comparison between two checkouts, or when the full run is too long (the mesh renderer's
remembered lid states pay off less on fewer clips, so a subset's ratio is higher than the full
run's). Each run starts from an empty folder and, for the mesh, from unbuilt characters (their
meshes and the cached static part of the blink view are rebuilt, as in a fresh ``perceptlab
stimuli build``), so nothing is skipped as up to date. The stimulus list is read from
``experiments/blink-profiles.csv`` (its ``make.*`` columns), so the bench measures what
``perceptlab stimuli build [--render mesh] [--jobs N]`` does for that design.
"""

from __future__ import annotations

import argparse
import csv
import os
import resource
import shutil
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from perceptlab.stimuli.mesh.views import clear_caches, use_renderer  # noqa: E402
from perceptlab.stimuli.models.recordings import blink_data  # noqa: E402
from perceptlab.stimuli.pipeline.build import ClipSpec, build_clips  # noqa: E402
from perceptlab.stimuli.pipeline.workers import default_jobs  # noqa: E402

FACTORS = ("profile", "duration", "character")


def specs() -> list[ClipSpec]:
    """The design's 200 stimuli as ClipSpecs."""
    with (ROOT / "experiments" / "blink-profiles.csv").open(newline="") as fh:
        rows = list(csv.DictReader(fh))
    return [
        ClipSpec(
            r["id"],
            r["file"],
            {f: r[f] for f in FACTORS},
            {k[5:]: v for k, v in r.items() if k.startswith("make.") and v != ""},
        )
        for r in rows
    ]


def _cpu() -> float:
    own = resource.getrusage(resource.RUSAGE_SELF)
    kids = resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + kids.ru_utime + kids.ru_stime


def run(clips: list[ClipSpec], render: str, jobs: int, out: Path | None) -> tuple[float, float]:
    """(wall, CPU) seconds to build ``clips`` with ``render`` on ``jobs`` workers, from empty."""
    folder = Path(tempfile.mkdtemp(prefix="bench-stimuli-")) if out is None else out
    shutil.rmtree(folder, ignore_errors=True)
    clear_caches()
    cpu, start = _cpu(), time.perf_counter()
    build_clips(use_renderer(clips, render), folder, progress=False, jobs=jobs)
    wall, cpu = time.perf_counter() - start, _cpu() - cpu
    if out is None:
        shutil.rmtree(folder)
    return wall, cpu


def _load() -> str:
    return " ".join(f"{x:.2f}" for x in os.getloadavg())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--render", choices=["schematic", "mesh", "both"], default="both")
    parser.add_argument(
        "--jobs", type=int, default=default_jobs(), help="the parallel runs' workers"
    )
    parser.add_argument("--no-serial", action="store_true", help="skip the one-worker runs")
    parser.add_argument("--subset", type=int, default=None, help="time N evenly spaced clips")
    parser.add_argument("--out", type=Path, default=None)
    args = parser.parse_args()
    clips = specs()
    if args.subset:
        step = max(1, len(clips) // args.subset)
        clips = clips[::step][: args.subset]
    blink_data()  # fit the model once, as a long-running build would; timed separately below
    t0 = time.perf_counter()
    blink_data.cache_clear()
    blink_data()
    fit = time.perf_counter() - t0
    renders = ["schematic", "mesh"] if args.render == "both" else [args.render]
    counts = sorted({args.jobs} | (set() if args.no_serial else {1}))
    configs = [(r, j) for j in counts for r in renders]
    times: dict[tuple[str, int], list[tuple[float, float]]] = {c: [] for c in configs}
    print(f"clips: {len(clips)}  cpus: {default_jobs()}  model fit: {fit:.2f} s  load: {_load()}")
    for i in range(args.repeats):
        for render, jobs in configs:
            wall, cpu = run(clips, render, jobs, args.out)
            times[render, jobs].append((wall, cpu))
            print(
                f"run {i + 1} {render} jobs={jobs}: {len(clips)} clips in {wall:.2f} s "
                f"(CPU {cpu:.2f} s)  load: {_load()}",
                flush=True,
            )
    medians = {}
    for (render, jobs), rows in times.items():
        wall = statistics.median(w for w, _ in rows)
        cpu = statistics.median(c for _, c in rows)
        medians[render, jobs] = (wall, cpu)
        print(
            f"{render} jobs={jobs}: median {wall:.2f} s  per clip: "
            f"{1000 * wall / len(clips):.0f} ms  CPU {cpu:.2f} s"
        )
    for render in renders:
        if (render, 1) in medians and args.jobs != 1:
            (w1, c1), (wn, cn) = medians[render, 1], medians[render, args.jobs]
            print(
                f"ratio {render} {args.jobs} workers / 1 worker: wall {wn / w1:.2f}  "
                f"CPU {cn / c1:.2f}  (goal on 2 cores: wall <= 0.5)"
            )
    for jobs in counts:
        if len(renders) == 2:
            (ws, cs), (wm, cm) = medians["schematic", jobs], medians["mesh", jobs]
            print(
                f"ratio mesh / schematic, jobs={jobs}: wall {wm / ws:.2f}  CPU {cm / cs:.2f}  "
                "(goal: <= 3)"
            )
    print(f"load at the end: {_load()}")


if __name__ == "__main__":
    main()
