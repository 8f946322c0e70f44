"""Time clips rendered on demand (server/catalog/rendering.py) against the offline build of the same
clips: latency of ``Renderer.ensure`` for a clip not on disk, and clips per second.

Run: ``python bench/ondemand.py [--clips 26] [--repeats 3] [--workers 1 2]``. The clips are
blinks at 30 fps and 320 × 240 as an adaptive procedure asks for them: durations 7 … 13 frames
in steps of 0.5 for the model and the SL profile (26 clips; ``--clips N`` takes the first N),
named as the server names them (``clip_file``). Each repeat measures, in turn, for each worker
count W (every measurement starts from an empty folder, so every clip is cold):

- ``offline``: ``build_clips`` of the clips with ``jobs=W``: clips per second;
- ``one at a time``: ``ensure`` of each clip, waiting for it before asking for the next, on a
  renderer whose W workers are started and warm: the latency a participant sees when nothing
  else is being rendered (median and 95th percentile over the clips);
- ``all at once``: ``ensure`` of every clip at the same moment: clips per second, and the
  latency of each (which includes its wait in the queue).

It prints each run and then the medians over the repeats, with the ratios on-demand / offline
(throughput) and latency / the offline build's seconds per clip. The first renderer of the
process also pays for starting the workers' fork server (loading the code and fitting the blink
model); that start-up is printed once, apart.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
import time
from concurrent.futures import Future, wait
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from perceptlab.server.catalog.rendering import Renderer  # noqa: E402
from perceptlab.server.design.adaptive import clip_file  # noqa: E402
from perceptlab.server.design.schema import Clips  # noqa: E402
from perceptlab.stimuli.models.recordings import blink_data  # noqa: E402
from perceptlab.stimuli.pipeline.build import ClipSpec, build_clips  # noqa: E402

CLIPS = Clips(fps=30, width=320, height=240)
SIZE = (CLIPS.fps, CLIPS.width, CLIPS.height)


def grid(n: int) -> list[tuple[str, dict]]:
    """(file, make) of the first ``n`` clips of the model and SL grids, 7 … 13 by 0.5."""
    makes = [
        {"model": "blink", "profile": profile, "duration_frames": d / 2 if d % 2 else d // 2}
        for d in range(14, 27)
        for profile in ("model", "SL")
    ]
    return [(clip_file(m, CLIPS), m) for m in makes[:n]]


def _folder() -> Path:
    return Path(tempfile.mkdtemp(prefix="bench-ondemand-"))


def offline(clips: list[tuple[str, dict]], jobs: int) -> float:
    """Wall seconds of ``build_clips`` of ``clips`` on ``jobs`` workers, into an empty folder."""
    specs = [ClipSpec(f"c{i}", file, {}, make) for i, (file, make) in enumerate(clips)]
    start = time.perf_counter()
    build_clips(specs, _folder(), fps=CLIPS.fps, width=CLIPS.width, height=CLIPS.height,
                progress=False, jobs=jobs)  # fmt: skip
    return time.perf_counter() - start


def one_at_a_time(renderer: Renderer, clips: list[tuple[str, dict]]) -> list[float]:
    """Seconds from ``ensure`` to the file's being there, each clip alone."""
    root, out = _folder(), []
    for file, make in clips:
        start = time.perf_counter()
        renderer.ensure(root, file, make, *SIZE).result()
        out.append(time.perf_counter() - start)
    return out


def all_at_once(renderer: Renderer, clips: list[tuple[str, dict]]) -> tuple[float, list[float]]:
    """(wall seconds until every clip is there, each clip's seconds), all asked for at once."""
    root, done = _folder(), {}
    start = time.perf_counter()
    futures: list[Future] = []
    for i, (file, make) in enumerate(clips):
        future = renderer.ensure(root, file, make, *SIZE)
        future.add_done_callback(lambda _f, i=i: done.__setitem__(i, time.perf_counter()))
        futures.append(future)
    wait(futures)
    for future in futures:
        future.result()
    wall = time.perf_counter() - start
    return wall, [done[i] - start for i in range(len(clips))]


def p95(values: list[float]) -> float:
    return statistics.quantiles(values, n=20, method="inclusive")[-1]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--clips", type=int, default=26)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    args = parser.parse_args()
    clips = grid(args.clips)
    blink_data()  # the offline build's parent process fits the model once, as a real build does
    print(f"{len(clips)} blink clips at {CLIPS.width}x{CLIPS.height}, {CLIPS.fps} fps; "
          f"load average before {os.getloadavg()[0]:.1f}")  # fmt: skip
    start = time.perf_counter()
    with Renderer(1) as first:
        first.ensure(_folder(), "warm.mp4", {"model": "blink"}, *SIZE).result()
    print(
        f"start-up: first clip of the process's first renderer {time.perf_counter() - start:.2f} s"
    )
    runs: dict[int, dict[str, list[float]]] = {w: {} for w in args.workers}
    for repeat in range(1, args.repeats + 1):
        for workers in args.workers:
            r = runs[workers]
            build = offline(clips, workers)
            with Renderer(workers) as renderer:
                for _ in range(workers):  # started and warm: not what is measured here
                    renderer.ensure(_folder(), "warm.mp4", {"model": "blink"}, *SIZE).result()
                alone = one_at_a_time(renderer, clips)
                wall, queued = all_at_once(renderer, clips)
            for key, value in (
                ("offline clips/s", len(clips) / build),
                ("offline s/clip", build / len(clips)),
                ("alone median s", statistics.median(alone)),
                ("alone p95 s", p95(alone)),
                ("burst clips/s", len(clips) / wall),
                ("burst median s", statistics.median(queued)),
                ("burst p95 s", p95(queued)),
            ):
                r.setdefault(key, []).append(value)
            print(f"repeat {repeat}, {workers} worker(s): offline {build:.2f} s "
                  f"({len(clips) / build:.2f} clips/s); one at a time median "
                  f"{statistics.median(alone):.3f} s, p95 {p95(alone):.3f} s; all at once "
                  f"{wall:.2f} s ({len(clips) / wall:.2f} clips/s), median "
                  f"{statistics.median(queued):.2f} s, p95 {p95(queued):.2f} s")  # fmt: skip
    print(f"load average after {os.getloadavg()[0]:.1f}; medians over {args.repeats} repeat(s):")
    for workers, r in runs.items():
        m = {k: statistics.median(v) for k, v in r.items()}
        slower = m["alone median s"] / m["offline s/clip"]
        print(f"  {workers} worker(s): offline {m['offline clips/s']:.2f} clips/s "
              f"({m['offline s/clip']:.3f} s/clip); one at a time {m['alone median s']:.3f} s "
              f"median, {m['alone p95 s']:.3f} s p95 (x{slower:.2f}"
              f" the offline s/clip); all at once {m['burst clips/s']:.2f} clips/s "
              f"(x{m['burst clips/s'] / m['offline clips/s']:.2f} offline), latency "
              f"{m['burst median s']:.2f} s median, {m['burst p95 s']:.2f} s p95")  # fmt: skip


if __name__ == "__main__":
    main()
