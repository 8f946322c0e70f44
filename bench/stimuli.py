"""Time building the 200 clips of blink-profiles (5 profiles × 4 durations × 5 exemplars ×
2 characters) from scratch, at the design's 30 fps and 320 × 240, with one worker and with every
core, with either renderer.

Run: ``python bench/stimuli.py [--repeats 3] [--render schematic|mesh|both] [--jobs N]
[--no-serial] [--subset N] [--out DIR] [--smile-frames N] [--smile-size WxH]``. Each repeat
builds every configuration once, in turn (so all see the same machine load): each renderer
with one worker (``jobs=1``, in this process) and with ``--jobs`` workers (default: every
core). It prints each run, the medians, the load average before and after, and the ratios of
the medians in wall-clock and CPU time (this process plus its workers and their ffmpeg encoders):

- ``N workers / 1 worker`` per renderer: the parallel build's share of the serial build's time
  (the goal on 2 cores: 0.5 or less);
- ``mesh / schematic`` at each worker count (the goal: 3 or less).

Then it times single smile frames (``--smile-frames N`` per character, default 5; 0 skips
them) at ``--smile-size`` (default 640x480) for SD, KB and CP with either renderer: each view
is built once (its time printed apart), then N poses between neutral and the character's
peak, each a different pose (so no frame is a held one the view returns from memory), each
timed alone; the median per frame, the mesh's against the goal of 0.3 s, and mesh / schematic.
Last comes a table of the medians, the ratios and their goals.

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

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from perceptlab.stimuli.mesh.views import MeshFace, clear_caches, use_renderer  # noqa: E402
from perceptlab.stimuli.models.recordings import blink_data  # noqa: E402
from perceptlab.stimuli.pipeline.build import ClipSpec, build_clips  # noqa: E402
from perceptlab.stimuli.pipeline.smile_clip import character_blendshapes  # noqa: E402
from perceptlab.stimuli.pipeline.workers import default_jobs  # noqa: E402
from perceptlab.stimuli.schematic.face import character  # noqa: E402
from perceptlab.stimuli.schematic.head import SmileFace  # noqa: E402

FACTORS = ("profile", "duration", "character")
SMILE_CHARACTERS = ("SD", "KB", "CP")
SMILE_FRAME_GOAL_S = 0.3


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


def smile_frames(
    name: str, render: str, width: int, height: int, n: int
) -> tuple[float, list[tuple[float, float]]]:
    """Seconds to build ``name``'s smile view, and (wall, CPU) seconds of each of ``n``
    distinct smile frames (CPU: this process's, so other work on the machine counts less)."""
    clear_caches()
    start = time.perf_counter()
    if render == "mesh":
        view = MeshFace(name, height, width)
    else:
        view = SmileFace(character(name), height, width)
    built = time.perf_counter() - start
    neutral, peak = character_blendshapes(name)
    times = []
    for w in np.linspace(0.1, 1.0, n):
        pose = neutral + w * (peak - neutral)
        cpu, start = time.process_time(), time.perf_counter()
        view.draw(pose, 0.0, 2.0 * w, 0.5 * w, neutral=neutral, weight=float(w))
        times.append((time.perf_counter() - start, time.process_time() - cpu))
    return built, times


def _size(text: str) -> tuple[int, int]:
    width, _, height = text.lower().partition("x")
    return int(width), int(height)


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
    parser.add_argument("--smile-frames", type=int, default=5, help="timed per character; 0: none")
    parser.add_argument("--smile-size", type=_size, default=(640, 480), metavar="WxH")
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
    table: list[tuple[str, str, str]] = []
    for jobs in counts:
        if len(renders) == 2:
            (ws, cs), (wm, cm) = medians["schematic", jobs], medians["mesh", jobs]
            print(
                f"ratio mesh / schematic, jobs={jobs}: wall {wm / ws:.2f}  CPU {cm / cs:.2f}  "
                "(goal: <= 3)"
            )
            table.append(
                (
                    f"build, {len(clips)} clips, jobs={jobs}: mesh / schematic",
                    f"wall {wm / ws:.2f} ({wm:.1f} / {ws:.1f} s), CPU {cm / cs:.2f}",
                    "<= 3",
                )
            )
    if args.smile_frames > 0:
        width, height = args.smile_size
        frame: dict[str, list[tuple[float, float]]] = {r: [] for r in renders}
        for name in SMILE_CHARACTERS:
            for render in renders:
                built, times = smile_frames(name, render, width, height, args.smile_frames)
                frame[render] += times
                walls = [w for w, _ in times]
                print(
                    f"smile frame {name} {render} {width}x{height}: view built in {built:.2f} s, "
                    f"frames median {statistics.median(walls):.3f} s (min {min(walls):.3f}, "
                    f"max {max(walls):.3f}), CPU {statistics.median(c for _, c in times):.3f} s"
                    f"  load: {_load()}",
                    flush=True,
                )
        med = {
            r: (statistics.median(w for w, _ in t), statistics.median(c for _, c in t))
            for r, t in frame.items()
        }
        for render in renders:
            goal = f"< {SMILE_FRAME_GOAL_S} s" if render == "mesh" else ""
            wall, cpu = med[render]
            table.append(
                (f"smile frame {width}x{height}, {render}", f"{wall:.3f} s (CPU {cpu:.3f} s)", goal)
            )
        if len(renders) == 2:
            ratio = med["mesh"][0] / med["schematic"][0]
            table.append((f"smile frame {width}x{height}: mesh / schematic", f"{ratio:.2f}", ""))
    print(f"load at the end: {_load()}")
    if table:
        wide = max(len(row[0]) for row in table)
        value = max(len(row[1]) for row in table)
        print(f"\n{'measure':<{wide}}  {'median':<{value}}  goal")
        for name, figure, goal in table:
            print(f"{name:<{wide}}  {figure:<{value}}  {goal}")


if __name__ == "__main__":
    main()
