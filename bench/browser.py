"""Playback in headless Chromium: key press to the clip's first frame, with the clip preloaded.

A whole demo session runs by keyboard against `perceptlab serve`; the page measures each trial's
delay (requestVideoFrameCallback) and dropped frames and stores them with the response. The
baseline, in the same browser and run, is the same clips started on demand (a new <video> with
the clip's URL, not preloaded). Printed: medians, the ratio of the two, and the median against
one 60 Hz frame (16.7 ms, the goal).

    .venv/bin/python bench/browser.py [--sessions N]
"""

from __future__ import annotations

import argparse
import shutil
import statistics
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from bench.harness import ServerProcess, fresh_database  # noqa: E402

FRAME_MS = 1000 / 60
FLAGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
]
ON_DEMAND = """async (url) => {
  const video = document.createElement('video');
  video.muted = true;
  document.body.append(video);
  const pressed = performance.now();
  video.src = url + '?on-demand=' + Math.random();
  const shown = new Promise((ok) =>
    video.requestVideoFrameCallback((now, f) => ok(f.presentationTime || now)));
  await video.play();
  const delay = (await shown) - pressed;
  video.remove();
  return delay;
}"""


def session(page, url: str) -> list[str]:
    """One demo session by keyboard; returns the clip URLs it played."""
    page.goto(f"{url}/e/demo")
    for screen in ("consent", "instructions"):
        page.wait_for_selector(f"body[data-screen='{screen}']")
        page.keyboard.press("Enter")
    for index in range(20):
        if index == 2:
            page.wait_for_selector("body[data-screen='interlude']")
            page.keyboard.press("Enter")
        page.wait_for_selector(f"body[data-trial='{index}'][data-phase='ready']")
        page.keyboard.press("Space")
        page.wait_for_selector(f"body[data-trial='{index}'][data-phase='rating']")
        page.keyboard.press("4")
    page.wait_for_selector("body[data-screen='done']")
    return page.evaluate(
        "[...new Set(performance.getEntriesByType('resource')"
        ".map((e) => e.name).filter((n) => n.endsWith('.mp4')))]"
    )


def demo_folder(root: Path) -> Path:
    """The demo design (YAML and stimulus CSV) in a folder of its own, its clips built."""
    from perceptlab.server.design.loading import load_design
    from perceptlab.stimuli.pipeline.build import ClipSpec, build_clips

    folder = root / "experiments"
    folder.mkdir()
    for name in ("demo.yaml", "demo.csv"):
        shutil.copy(ROOT / "experiments" / name, folder / name)
    loaded = load_design(folder / "demo.yaml", check_files=False)
    specs = [
        ClipSpec(s.id, s.file, dict(s.levels), dict(s.make)) for s in loaded.design.every_stimulus
    ]
    build_clips(specs, loaded.clip_dir, progress=False)
    return folder


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sessions", type=int, default=3)
    args = parser.parse_args()
    from perceptlab.server.store.db import make_engine
    from playwright.sync_api import sync_playwright
    from sqlalchemy import text

    with (
        tempfile.TemporaryDirectory() as tmp,
        fresh_database("sqlite", Path(tmp)) as url,
    ):
        folder = demo_folder(Path(tmp))
        server = ServerProcess(url, folder, Path(tmp) / "server.log")
        server.start()
        on_demand: list[float] = []
        try:
            with sync_playwright() as playwright:
                browser = playwright.chromium.launch(
                    executable_path="/usr/bin/chromium", args=FLAGS
                )
                for _ in range(args.sessions):
                    page = browser.new_context().new_page()
                    clips = session(page, server.url)
                    on_demand += [page.evaluate(ON_DEMAND, clip) for clip in clips]
                    page.context.close()
                browser.close()
        finally:
            server.stop()
        engine = make_engine(url)
        with engine.connect() as connection:
            rows = connection.execute(text("select play_delay_ms, dropped_frames from responses"))
            delays, dropped = zip(*rows.all(), strict=True)
    return report([d for d in delays if d is not None], list(dropped), on_demand)


def report(preloaded: list[float], dropped: list[int], on_demand: list[float]) -> int:
    median, baseline = statistics.median(preloaded), statistics.median(on_demand)
    print(f"trials measured: {len(preloaded)} preloaded, {len(on_demand)} on demand")
    print(
        f"key press to first frame, preloaded: median {median:.1f} ms, max {max(preloaded):.1f} ms"
    )
    print(f"same clips started on demand (baseline): median {baseline:.1f} ms")
    print(f"ratio preloaded / on demand: {median / baseline:.2f}")
    print(
        f"median / one 60 Hz frame ({FRAME_MS:.1f} ms): {median / FRAME_MS:.2f} "
        f"({'within' if median <= FRAME_MS else 'over'} the goal)"
    )
    print(f"dropped frames: {sum(dropped)} in {len(dropped)} trials")
    return 0


if __name__ == "__main__":
    sys.exit(main())
