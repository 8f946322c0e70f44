"""Clips rendered on demand (server/catalog/rendering.py): real worker processes and real ffmpeg.

An on-demand clip is byte for byte what `perceptlab stimuli build` renders for a stimulus with the
same make (before it pads the design's stimuli to one size, padding.py); one file is rendered
once however many ask for it; rendering off says what to do; a killed worker fails its clip and
the pool goes on.
"""

from __future__ import annotations

import asyncio
import os
import signal
import subprocess
import sys
import time
from concurrent.futures import CancelledError, ThreadPoolExecutor, wait
from pathlib import Path

import pytest
from perceptlab.server.catalog.rendering import ClipMissing, Renderer, RenderError
from perceptlab.server.config import Settings
from perceptlab.server.design.adaptive import clip_file
from perceptlab.server.design.schema import Clips
from perceptlab.stimuli.pipeline.padding import natural_size

CLIPS = Clips(fps=30, width=128, height=96)
MAKES = {
    "whole": {"model": "blink", "profile": "model", "duration_frames": 9},
    "half": {"model": "blink", "profile": "AL", "duration_frames": 7.5, "exemplar": 3},
    "smile": {"model": "smile", "smile_type": "model", "sample": 2, "lead_ms": 100, "tail_ms": 100},
}
DESIGN = f"""\
slug: render-test
title: Render test
consent: Test consent.
instructions: Rate each clip.
scale: {{type: likert, points: 7}}
factors:
  - name: clip
    levels: [whole, half, smile]
stimuli:
  - {{id: whole, file: whole.mp4, levels: {{clip: whole}}, make: {MAKES["whole"]}}}
  - {{id: half, file: half.mp4, levels: {{clip: half}}, make: {MAKES["half"]}}}
  - {{id: smile, file: smile.mp4, levels: {{clip: smile}}, make: {MAKES["smile"]}}}
clips: {{dir: clips, fps: {CLIPS.fps}, width: {CLIPS.width}, height: {CLIPS.height}}}
"""


def _size(clips: Clips = CLIPS) -> tuple[int, int, int]:
    return clips.fps, clips.width, clips.height


@pytest.fixture(scope="module")
def renderer():
    with Renderer(2) as pool:
        yield pool


@pytest.mark.slow
def test_on_demand_clips_are_the_bytes_the_offline_build_writes(tmp_path, renderer):
    (tmp_path / "design.yaml").write_text(DESIGN)
    built = subprocess.run(
        [sys.executable, "-m", "perceptlab", "stimuli", "build", "--quiet", "design.yaml"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert built.returncode == 0, built.stderr
    served = tmp_path / "served"
    files = {name: clip_file(make, CLIPS) for name, make in MAKES.items()}
    futures = {n: renderer.ensure(served, files[n], m, *_size()) for n, m in MAKES.items()}
    for name, future in futures.items():
        path = future.result(timeout=120)
        assert path == (served / files[name]).resolve()
        offline = tmp_path / "clips" / f"{name}.mp4"
        assert path.read_bytes() == offline.read_bytes()[: natural_size(offline)], name
        assert path.with_suffix(".csv").read_bytes() == offline.with_suffix(".csv").read_bytes()
    assert sorted(p.name for p in (served / "adaptive").iterdir()) == sorted(
        Path(f).name for file in files.values() for f in (file, file[:-4] + ".csv")
    )  # and no temporary file left


@pytest.mark.slow
def test_concurrent_requests_for_one_file_render_it_once(tmp_path, renderer):
    make = {"model": "blink", "profile": "SL", "duration_frames": 8.5}
    file = clip_file(make, CLIPS)
    before = renderer.rendered
    with ThreadPoolExecutor(10) as callers:
        asked = [callers.submit(renderer.ensure, tmp_path, file, make, *_size()) for _ in range(10)]
        futures = [a.result() for a in asked]
    futures.append(renderer.prefetch(tmp_path, file, make, *_size()))
    paths = {f.result(timeout=120) for f in futures}
    assert paths == {(tmp_path / file).resolve()}
    assert renderer.rendered - before == 1
    # Once it is there it is never rendered again, and the future is done at once.
    again = renderer.ensure(tmp_path, file, make, *_size())
    assert again.done() and again.result() == (tmp_path / file).resolve()
    assert renderer.rendered - before == 1


@pytest.mark.slow
def test_two_server_processes_rendering_one_clip_at_once_agree(tmp_path, renderer):
    make = {"model": "blink", "profile": "SL-ease", "duration_frames": 12.5}
    file = clip_file(make, CLIPS)
    alone = renderer.ensure(tmp_path / "alone", file, make, *_size()).result(timeout=120)
    with Renderer(1) as other:
        ours = renderer.ensure(tmp_path / "shared", file, make, *_size())
        theirs = other.ensure(tmp_path / "shared", file, make, *_size())
        assert ours.result(timeout=120) == theirs.result(timeout=120)
    assert ours.result().read_bytes() == alone.read_bytes()
    assert len(list(ours.result().parent.iterdir())) == 2  # the clip and its curve CSV


def test_a_cancelled_wait_leaves_the_render_to_the_others(tmp_path, renderer):
    make = {"model": "blink", "duration_frames": 10.5}
    file = clip_file(make, CLIPS)
    impatient = renderer.ensure(tmp_path, file, make, *_size())
    patient = renderer.ensure(tmp_path, file, make, *_size())
    impatient.cancel()
    assert patient.result(timeout=120).is_file()


def test_an_async_wait_that_times_out_leaves_the_render_going(tmp_path, renderer):
    make = {"model": "blink", "profile": "AL-ease", "duration_frames": 11.5}
    file = clip_file(make, CLIPS)

    async def ask() -> Path:
        with pytest.raises(asyncio.TimeoutError):
            await asyncio.wait_for(
                asyncio.wrap_future(renderer.ensure(tmp_path, file, make, *_size())), 0.001
            )
        return await asyncio.wrap_future(renderer.ensure(tmp_path, file, make, *_size()))

    before = renderer.rendered
    assert asyncio.run(ask()).is_file()
    assert renderer.rendered - before == 1  # the second request joined the first one's render


def test_needed_clips_go_first_and_old_prefetches_are_dropped(tmp_path):
    makes = [{"model": "blink", "duration_frames": 3 + i / 10} for i in range(4)]
    with Renderer(1, queue_limit=2) as pool:
        first = pool.ensure(tmp_path, "first.mp4", makes[0], *_size())
        while pool.queued:  # handed to the worker, which is busy with it
            time.sleep(0.01)
        old = pool.prefetch(tmp_path, "old.mp4", makes[1], *_size())
        new = pool.prefetch(tmp_path, "new.mp4", makes[2], *_size())
        needed = pool.ensure(tmp_path, "needed.mp4", makes[3], *_size())
        with pytest.raises(CancelledError):  # three waiting, two allowed: the oldest prefetch
            old.result(timeout=0)
        wait([first, needed, new], timeout=120)
        mtimes = [(tmp_path / f).stat().st_mtime_ns for f in ("first.mp4", "needed.mp4", "new.mp4")]
        assert mtimes == sorted(mtimes)
        assert not (tmp_path / "old.mp4").exists()


def test_a_prefetched_clip_someone_then_waits_for_goes_first(tmp_path):
    makes = [{"model": "blink", "duration_frames": 4 + i / 10} for i in range(3)]
    with Renderer(1) as pool:
        busy = pool.ensure(tmp_path, "busy.mp4", makes[0], *_size())
        while pool.queued:
            time.sleep(0.01)
        early = pool.prefetch(tmp_path, "early.mp4", makes[1], *_size())
        late = pool.prefetch(tmp_path, "late.mp4", makes[2], *_size())
        awaited = pool.ensure(tmp_path, "late.mp4", makes[2], *_size())
        wait([busy, early, late, awaited], timeout=120)
        assert late.result() == awaited.result()
        assert (tmp_path / "late.mp4").stat().st_mtime_ns < (
            tmp_path / "early.mp4"
        ).stat().st_mtime_ns
        assert pool.rendered == 3


def test_rendering_off_names_the_file_and_the_build_command(tmp_path):
    assert Settings(render_workers=0).render_workers == 0
    with pytest.raises(ValueError, match="PERCEPTLAB_RENDER_WORKERS must be 0"):
        Settings(render_workers=-1)
    with Renderer(0) as off:
        (tmp_path / "adaptive").mkdir()
        (tmp_path / "adaptive" / "there.mp4").write_bytes(b"built offline")
        assert off.ensure(tmp_path, "adaptive/there.mp4", {}, *_size()).result(timeout=0)
        missing = off.ensure(tmp_path, "adaptive/gone.mp4", {}, *_size())
        assert missing.done()  # at once: nothing is waited for
        with pytest.raises(ClipMissing, match=r"'adaptive/gone.mp4'.*perceptlab stimuli build"):
            missing.result(timeout=0)
        assert off.pids == []


def test_a_bad_make_fails_its_clip_naming_the_file_and_key(tmp_path, renderer):
    future = renderer.ensure(
        tmp_path, "bad.mp4", {"model": "blink", "duration_frames": 7.25}, 30, 128, 96
    )
    with pytest.raises(RenderError, match=r"'bad.mp4': make key 'duration_frames'"):
        future.result(timeout=120)
    with pytest.raises(ValueError, match="relative"):
        renderer.ensure(tmp_path, "../escape.mp4", {}, *_size())


@pytest.mark.slow
def test_a_killed_worker_fails_its_clip_and_the_pool_goes_on(tmp_path):
    long_smile = {"model": "smile", "smile_type": "model", "lead_ms": 9000, "tail_ms": 9000}
    with Renderer(1) as pool:
        pool.ensure(tmp_path, "warm.mp4", {}, *_size()).result(timeout=120)
        [pid] = pool.pids
        doomed = pool.ensure(tmp_path, "doomed.mp4", long_smile, 30, 320, 240)
        time.sleep(0.3)
        assert not doomed.done()  # seconds of drawing: it is still being rendered
        os.kill(pid, signal.SIGKILL)
        with pytest.raises(RenderError, match=r"doomed.mp4: the worker process .* died"):
            doomed.result(timeout=60)
        after = pool.ensure(tmp_path, "after.mp4", {"model": "blink"}, *_size())
        assert after.result(timeout=120).is_file()
        assert pool.pids != [pid]
    assert sorted(p.name for p in tmp_path.iterdir()) == [
        "after.csv",
        "after.mp4",
        "warm.csv",
        "warm.mp4",
    ]  # the killed render left nothing behind


@pytest.mark.parametrize("workers", [0, 2])
def test_the_app_has_a_renderer_while_it_serves(tmp_path, sqlite_url, workers):
    from fastapi.testclient import TestClient
    from perceptlab.server.http.app import create_app

    (tmp_path / "experiments").mkdir()
    settings = Settings(
        database_url=sqlite_url, experiments_dir=tmp_path / "experiments", render_workers=workers
    )
    with TestClient(create_app(settings)) as client:
        renderer = client.app.state.renderer
        assert isinstance(renderer, Renderer) and renderer.workers == workers
        assert renderer.pids == []  # no worker is started before a clip is needed
    closed = renderer.ensure(tmp_path, "late.mp4", {}, *_size())  # shut down with the app
    with pytest.raises(ClipMissing if workers == 0 else RenderError):
        closed.result(timeout=0)


ADAPTIVE = """\
slug: adaptive-render
title: Adaptive render
consent: Test consent.
instructions: Choose.
trial: choice
adaptive:
  procedures:
    - name: model-up
      method: staircase
      parameter: duration_frames
      grid: {from: 8, to: 9, step: 0.5}
      alternatives:
        - {name: shorter, offset: -1, make: {model: blink}}
        - {name: longer, offset: 1, make: {model: blink}}
      yes_when: shorter
      start: 8
      steps: [0.5]
      stop: {trials: 2}
clips: {dir: clips, fps: 30, width: 32, height: 32}
"""


def test_an_adaptive_design_starts_the_workers_with_the_app(tmp_path, sqlite_url):
    from fastapi.testclient import TestClient
    from perceptlab.server.http.app import create_app

    (tmp_path / "experiments").mkdir()
    (tmp_path / "experiments" / "adaptive.yaml").write_text(ADAPTIVE)
    settings = Settings(database_url=sqlite_url, experiments_dir=tmp_path / "experiments")
    with TestClient(create_app(settings)) as client:
        assert client.app.state.registry.slugs() == ["adaptive-render"]
        renderer, deadline = client.app.state.renderer, time.monotonic() + 60
        while not renderer.pids and time.monotonic() < deadline:
            time.sleep(0.05)  # started in the background: the app does not wait for them
        assert len(renderer.pids) == 1
