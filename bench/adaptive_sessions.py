"""How long adaptive sessions wait for their clips: concurrent sessions through the participant API
of a live server that renders the clips on demand (nothing built beforehand).

Run: ``python bench/adaptive_sessions.py [--sessions 20] [--workers 2] [--think 3.0]
[--db sqlite|postgresql]``. The design has two interleaved 1-up-1-down staircases over the blink
duration (7 … 13 frames in steps of 0.5, the alternatives at x - 1 and x + 1: 34 clips at 30 fps
and 320 × 240), one for the model and one for the SL profile, 14 trials each. Each simulated
participant starts, then for every trial asks for its state (the reply waits until the trial's
clips exist, or says 503 Retry-After: 1 and is asked again), "watches" both clips for
``--think`` seconds (two 1.2 s clips and the gap: about 3 s on the page) and answers at random.

The wait measured is from the acknowledged answer to the state reply that gives the next trial's
clips: what a participant waits for a clip beyond the page's own work (and, apart, from the
start request to the first trial's clips). It prints the median, 95th and 99th percentiles and
maximum over every trial of every session, the replies that said 503, and the clips the server
rendered.
"""

from __future__ import annotations

import argparse
import json
import os
import random
import statistics
import sys
import tempfile
import time
import uuid
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import httpx

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from bench.harness import ServerProcess, fresh_database  # noqa: E402

PROCEDURE = """
    - name: {name}
      method: staircase
      parameter: duration_frames
      grid: {{from: 7, to: 13, step: 0.5}}
      levels: {{profile: {profile}}}
      alternatives:
        - {{name: shorter, offset: -1, make: {{model: blink, profile: {profile}, exemplar: 3}}}}
        - {{name: longer, offset: 1, make: {{model: blink, profile: {profile}, exemplar: 3}}}}
      yes_when: shorter
      start: {start}
      steps: [1, 0.5]
      stop: {{reversals: 8, trials: 14}}
"""
DESIGN = (
    """slug: bench-adaptive
title: Adaptive bench
trial: choice
clips: {dir: clips, fps: 30, width: 320, height: 240}
adaptive:
  interleave: random
  procedures:"""
    + PROCEDURE.format(name="model", profile="model", start=8)
    + PROCEDURE.format(name="linear", profile="SL", start=12)
)


def state(client: httpx.Client, token: str) -> tuple[dict, int]:
    """The state once its clips are ready, and the 503s it took."""
    retries = 0
    while True:
        reply = client.get(f"/api/participants/{token}")
        if reply.status_code == 503:
            retries += 1
            time.sleep(float(reply.headers.get("Retry-After", "1")))
            continue
        reply.raise_for_status()
        return reply.json(), retries


def session(url: str, think: float, seed: int) -> tuple[list[float], int]:
    rng = random.Random(seed)
    waits, retries = [], 0
    with httpx.Client(base_url=url, timeout=60) as client:
        browser = uuid.uuid4().hex
        body = {"client_id": browser, "resume_secret": f"bench-secret-{browser}"}
        began = time.monotonic()
        while (
            reply := client.post("/api/e/bench-adaptive/participants", json=body)
        ).status_code == 503:
            retries += 1
            time.sleep(1)
        reply.raise_for_status()
        token = reply.json()["token"]
        current, more = state(client, token)
        waits.append(time.monotonic() - began)
        retries += more
        while current["next_index"] is not None:
            time.sleep(think)
            answer = {
                "trial_index": current["next_index"],
                "value": rng.choice([1, 2]),
                "rt_ms": 500,
                "plays": 1,
                "idempotency_key": uuid.uuid4().hex,
            }
            client.post(f"/api/participants/{token}/responses", json=answer).raise_for_status()
            asked = time.monotonic()
            current, more = state(client, token)
            waits.append(time.monotonic() - asked)
            retries += more
    return waits, retries


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--sessions", type=int, default=20)
    parser.add_argument("--workers", type=int, default=2, help="PERCEPTLAB_RENDER_WORKERS")
    parser.add_argument("--think", type=float, default=3.0, help="seconds per trial on the page")
    parser.add_argument("--db", choices=["sqlite", "postgresql"], default="sqlite")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory(prefix="perceptlab-bench-") as tmp:
        folder = Path(tmp) / "experiments"
        folder.mkdir()
        (folder / "bench-adaptive.yaml").write_text(DESIGN)
        with fresh_database(args.db, Path(tmp)) as database_url:
            os.environ["PERCEPTLAB_RENDER_WORKERS"] = str(args.workers)
            server = ServerProcess(database_url, folder, Path(tmp) / "server.log")
            server.start()
            try:
                time.sleep(5)  # the render workers start and render the first trials' clips
                with ThreadPoolExecutor(args.sessions) as pool:
                    results = list(
                        pool.map(
                            lambda seed: session(server.url, args.think, seed),
                            range(args.sessions),
                        )
                    )
            finally:
                server.stop()
        rendered = len(list((folder / "clips" / "adaptive").glob("*.mp4")))
    starts = sorted(found[0] for found, _ in results)
    waits = sorted(wait for found, _ in results for wait in found[1:])
    summary = {
        "sessions": args.sessions,
        "render_workers": args.workers,
        "db": args.db,
        "start_median_s": round(statistics.median(starts), 3),
        "start_max_s": round(starts[-1], 3),
        "trials": len(waits),
        "wait_median_s": round(statistics.median(waits), 3),
        "wait_p95_s": round(waits[int(0.95 * (len(waits) - 1))], 3),
        "wait_p99_s": round(waits[int(0.99 * (len(waits) - 1))], 3),
        "wait_max_s": round(waits[-1], 3),
        "waits_over_1s": sum(wait > 1 for wait in waits),
        "replies_503": sum(retries for _, retries in results),
        "clips_rendered": rendered,
        "cpus": os.cpu_count(),
    }
    print(json.dumps(summary, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
