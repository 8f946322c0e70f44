"""Clips rendered on demand: a pool of worker processes writing clips into a design's clips folder.

A clip the server needs and does not find is rendered by :class:`Renderer` with
:func:`perceptlab.stimuli.pipeline.build.render_clip`, the function ``perceptlab stimuli build``
renders
with, so an on-demand clip has the bytes the offline build gives the same ``make``, fps and size.

- ``ensure(...)`` gives a :class:`~concurrent.futures.Future` resolving to the clip's path once
  the file exists: at once if it is there, else when a worker has written it. ``prefetch(...)``
  asks for a clip that will be needed soon (the next trial's candidates) without waiting.
  In async code: ``await asyncio.wait_for(asyncio.wrap_future(renderer.ensure(...)), 2.0)``;
  a wait that times out cancels only that caller's future, never the render.
- **One render per file.** Requests for a file already queued or being rendered share that
  work (each caller gets its own future, so one caller's cancelled wait cancels nothing else).
  A file already on disk is never rendered again: the worker checks just before rendering.
- **Queue.** Needed clips go before prefetches, each kind first come first served. Beyond
  ``queue_limit`` waiting clips the oldest prefetch is dropped (its future cancelled): under
  load the newest prefetches are the likeliest to be needed. Needed clips are never dropped.
- **Several server processes** may share one clips folder: clips are written under temporary
  names and renamed (:mod:`perceptlab.stimuli.pipeline.clip_file`), so a reader never sees half a
  file;
  at worst two processes render one clip at once, with the same bytes.
- **Workers** are started on the first clip to render (or by :meth:`Renderer.start`) from a
  fork server (spawned where there is none; never forked from the threaded server), each on one
  BLAS thread with a one-thread encoder, so N workers use N cores. A worker loads the blink
  model when it starts (about 3 s here), so the first clip waits for that; the fork server
  loads them once, so a worker replacing one that died starts in milliseconds. As with any
  code starting processes, a script of your own must create a Renderer under
  ``if __name__ == "__main__":`` (uvicorn and pytest do).
- **A worker that dies** (killed, out of memory) fails the clip it was rendering with a
  :class:`RenderError` saying so; a new worker takes its place and the other clips go on.
- ``workers=0`` (``PERCEPTLAB_RENDER_WORKERS=0``) turns rendering off: only clips already on
  disk are served, and ``ensure`` of a missing one fails at once with :class:`ClipMissing`.
"""

from __future__ import annotations

import logging
import multiprocessing
import threading
import time
from collections import deque
from collections.abc import Mapping
from concurrent.futures import Future
from dataclasses import dataclass, field
from multiprocessing.connection import Connection, wait
from pathlib import Path
from typing import Any

from perceptlab.server.catalog.render_worker import RenderError, serve

log = logging.getLogger("perceptlab")

QUEUE_LIMIT = 256  # waiting clips beyond which the oldest prefetch is dropped
RESPAWN_PAUSE_S = 1.0  # after a worker died between clips (it may die at start-up again)
SUFFIXES = (".mp4", ".webm")


class ClipMissing(FileNotFoundError):
    """Rendering is off and the clip is not on disk."""


@dataclass(eq=False)
class _Job:
    path: Path
    label: str  # the file as the design's clips folder names it, for messages
    args: tuple[Any, ...]  # make, fps, width, height
    needed: bool
    future: Future[Path] = field(default_factory=Future)


@dataclass
class _Worker:
    process: Any
    conn: Connection
    job: _Job | None = None


def _follow(job_future: Future[Path]) -> Future[Path]:
    """A caller's own future with the job's outcome (cancelling it leaves the job alone)."""
    mine: Future[Path] = Future()

    def copy(done: Future[Path]) -> None:
        if mine.done():
            return
        if done.cancelled():
            mine.cancel()
        elif done.exception() is not None:
            mine.set_exception(done.exception())  # type: ignore[arg-type]
        else:
            mine.set_result(done.result())

    job_future.add_done_callback(copy)
    return mine


def _done(path: Path | None = None, error: BaseException | None = None) -> Future[Path]:
    future: Future[Path] = Future()
    if error is not None:
        future.set_exception(error)
    else:
        future.set_result(path)  # type: ignore[arg-type]
    return future


class Renderer:
    """Renders missing clips on ``workers`` processes (0: rendering off); see the module doc.

    Parameters
    ----------
    workers : int
        Worker processes (``PERCEPTLAB_RENDER_WORKERS``); 0 renders nothing.
    queue_limit : int
        Waiting clips beyond which the oldest prefetch is dropped.
    """

    def __init__(self, workers: int = 1, *, queue_limit: int = QUEUE_LIMIT) -> None:
        if workers < 0:
            raise ValueError(f"workers: must be >= 0, got {workers}")
        self.workers, self.queue_limit = workers, queue_limit
        self.rendered = 0  # clips the workers rendered (not those found on disk)
        self._lock = threading.Lock()
        self._jobs: dict[Path, _Job] = {}  # queued or being rendered, by path
        self._needed: deque[_Job] = deque()
        self._prefetch: deque[_Job] = deque()
        self._pool: list[_Worker] = []
        self._wake_r, self._wake_w = multiprocessing.Pipe(duplex=False)
        self._woken = False
        self._settle: list[tuple[Future[Path], bool | None, Any]] = []  # outside the lock
        self._closed = False
        self._stopped_by = "the renderer closed first"
        self._thread: threading.Thread | None = None
        self._respawn_at = 0.0

    # -- requests ---------------------------------------------------------------------------

    def ensure(
        self,
        root: Path,
        file: str,
        make: Mapping[str, object],
        fps: int,
        width: int,
        height: int,
    ) -> Future[Path]:
        """The path of clip ``file`` under ``root`` once it exists, rendering it if missing.

        Raises
        ------
        ValueError
            At once, if ``file`` is not a relative ``.mp4``/``.webm`` path inside ``root``.

        The future fails with :class:`ClipMissing` when rendering is off and the file is
        missing, with :class:`RenderError` when rendering fails.
        """
        return self._request(root, file, make, fps, width, height, needed=True)

    def prefetch(
        self,
        root: Path,
        file: str,
        make: Mapping[str, object],
        fps: int,
        width: int,
        height: int,
    ) -> Future[Path]:
        """As :meth:`ensure`, for a clip that may be needed soon: queued after needed clips
        and dropped first when the queue is long (its future is then cancelled)."""
        return self._request(root, file, make, fps, width, height, needed=False)

    def _request(
        self,
        root: Path,
        file: str,
        make: Mapping[str, object],
        fps: int,
        width: int,
        height: int,
        *,
        needed: bool,
    ) -> Future[Path]:
        rel = Path(file)
        if rel.is_absolute() or ".." in rel.parts or rel.suffix.lower() not in SUFFIXES:
            raise ValueError(f"file: {file!r} must be a relative .mp4/.webm path")
        path = Path(root).resolve() / rel
        if path.is_file():
            return _done(path)
        if self.workers == 0:
            return _done(
                error=ClipMissing(
                    f"clip {file!r} is not in {root} and rendering is off "
                    "(PERCEPTLAB_RENDER_WORKERS=0): build the design's grid of clips with "
                    "`perceptlab stimuli build DESIGN.yaml`"
                )
            )
        with self._lock:
            if self._closed:
                return _done(error=RenderError(f"{file}: {self._stopped_by}"))
            job = self._jobs.get(path)
            if job is None:
                job = _Job(path, rel.as_posix(), (dict(make), fps, width, height), needed)
                self._jobs[path] = job
                (self._needed if needed else self._prefetch).append(job)
            elif needed and not job.needed and job in self._prefetch:
                self._prefetch.remove(job)  # promoted: someone waits for it now
                job.needed = True
                self._needed.append(job)
            mine = _follow(job.future)
            self._trim()
            self._start_locked()
            self._wake()
        self._flush()
        return mine

    def _trim(self) -> None:
        while len(self._needed) + len(self._prefetch) > self.queue_limit and self._prefetch:
            dropped = self._prefetch.popleft()
            del self._jobs[dropped.path]
            self._settle.append((dropped.future, None, None))

    def _flush(self) -> None:
        """Settle futures outside the lock: their callbacks may ask for clips again."""
        with self._lock:
            settle, self._settle = self._settle, []
        for future, ok, value in settle:
            if future.done():
                continue
            if ok is None:
                future.cancel()
            elif ok:
                future.set_result(value)
            else:
                future.set_exception(value)

    @property
    def queued(self) -> int:
        """Clips waiting for a worker (not those being rendered)."""
        with self._lock:
            return len(self._needed) + len(self._prefetch)

    @property
    def pids(self) -> list[int]:
        """The worker processes' ids (empty before they start)."""
        with self._lock:
            return [w.process.pid for w in self._pool]

    # -- the pool ---------------------------------------------------------------------------

    def start(self) -> None:
        """Start the workers now rather than for the first clip (they load for a few s)."""
        with self._lock:
            if not self._closed and self.workers:
                self._start_locked()
                self._wake()

    def _start_locked(self) -> None:
        if self._thread is None:
            self._thread = threading.Thread(target=self._run, name="renderer", daemon=True)
            self._thread.start()

    def _wake(self) -> None:
        if not self._woken:  # one byte at most in the pipe: a send can never block
            self._woken = True
            self._wake_w.send_bytes(b"")

    def _spawn(self) -> _Worker:
        methods = multiprocessing.get_all_start_methods()
        ctx = multiprocessing.get_context("forkserver" if "forkserver" in methods else "spawn")
        if ctx.get_start_method() == "forkserver":
            ctx.set_forkserver_preload(["perceptlab.server.catalog.render_preload"])
        mine, theirs = ctx.Pipe()
        process = ctx.Process(target=serve, args=(theirs,), name="perceptlab-render", daemon=True)
        process.start()
        theirs.close()
        return _Worker(process, mine)

    def _run(self) -> None:
        try:
            while self._step():
                pass
        except Exception as exc:  # e.g. no worker could start: fail what waits, never hang it
            log.exception("the clip renderer stopped")
            self._stopped_by = f"the renderer stopped ({type(exc).__name__}: {exc})"
        finally:
            self._shut_down()

    def _step(self) -> bool:
        """Hand out clips, wait for a reply, a death or a request; False once closed."""
        with self._lock:
            if self._closed:
                return False
            missing = self.workers - len(self._pool)
        if missing and time.monotonic() >= self._respawn_at:
            born = [self._spawn() for _ in range(missing)]  # slow: not under the lock
            with self._lock:
                self._pool += born
        with self._lock:
            for worker in self._pool:
                if worker.job is None and (job := self._next()) is not None:
                    worker.job = job
                    make, fps, width, height = job.args
                    try:
                        worker.conn.send((str(job.path), make, fps, width, height, job.label))
                    except OSError:  # it died: its sentinel says so below
                        pass
            watched: list[Any] = [self._wake_r]
            for worker in self._pool:
                watched += [worker.conn, worker.process.sentinel]
            short = len(self._pool) < self.workers  # a worker waits to be born again
        pause = max(0.01, self._respawn_at - time.monotonic()) if short else None
        ready = set(wait(watched, timeout=pause))
        with self._lock:
            if self._wake_r in ready:
                while self._wake_r.poll():
                    self._wake_r.recv_bytes()
                self._woken = False
            for worker in list(self._pool):
                if worker.conn in ready or worker.conn.poll():
                    try:
                        ok, value = worker.conn.recv()
                    except (EOFError, OSError):
                        pass  # it died; its sentinel says so below
                    else:
                        self._finish(worker, ok, value)
                        continue
                if worker.process.sentinel in ready or not worker.process.is_alive():
                    self._buried(worker)
        self._flush()
        return True

    def _next(self) -> _Job | None:
        for queue in (self._needed, self._prefetch):
            while queue:
                job = queue.popleft()
                if not job.path.is_file():
                    return job
                self._resolve(job, True, False)  # another process wrote it meanwhile
        return None

    def _finish(self, worker: _Worker, ok: bool, value: Any) -> None:
        job, worker.job = worker.job, None
        if job is not None:
            self._resolve(job, ok, value)

    def _resolve(self, job: _Job, ok: bool, value: Any) -> None:
        self._jobs.pop(job.path, None)
        if ok:
            self.rendered += bool(value)
        self._settle.append((job.future, ok, job.path if ok else value))

    def _buried(self, worker: _Worker) -> None:
        worker.process.join()
        worker.conn.close()
        self._pool.remove(worker)
        code = worker.process.exitcode
        status = f"killed by signal {-code}" if code is not None and code < 0 else f"exit {code}"
        if worker.job is None:
            log.warning("a clip render worker died between clips (%s)", status)
            self._respawn_at = time.monotonic() + RESPAWN_PAUSE_S
            return
        path, pid = worker.job.path, worker.process.pid
        for left in path.parent.glob(f".{path.stem}.{pid}-*"):  # its temporary files
            left.unlink(missing_ok=True)
        message = (
            f"{worker.job.label}: the worker process rendering it died ({status}; out of "
            "memory?); the other clips go on"
        )
        log.error("%s", message)
        self._resolve(worker.job, False, RenderError(message))

    # -- closing ----------------------------------------------------------------------------

    def close(self) -> None:
        """Stop the workers; clips waiting or being rendered fail with :class:`RenderError`."""
        with self._lock:
            if self._closed:
                return
            self._closed = True
            thread = self._thread
            if thread is not None:
                self._wake()
        if thread is None:
            self._shut_down()
        elif thread is not threading.current_thread():  # not from a future's callback
            thread.join()

    def _shut_down(self) -> None:
        with self._lock:
            self._closed = True
            for worker in self._pool:
                if worker.job is None:
                    try:
                        worker.conn.send(None)
                    except OSError:
                        pass
                else:  # its SIGTERM unwinds the clip and removes its temporary files
                    worker.process.terminate()
            for job in self._jobs.values():
                self._settle.append(
                    (job.future, False, RenderError(f"{job.label}: {self._stopped_by}"))
                )
            self._jobs.clear()
            self._needed.clear()
            self._prefetch.clear()
            pool, self._pool = self._pool, []
        self._flush()
        for worker in pool:
            worker.process.join(timeout=10)
            if worker.process.is_alive():
                worker.process.kill()
                worker.process.join()
            worker.conn.close()

    def __enter__(self) -> Renderer:
        return self

    def __exit__(self, *_: object) -> None:
        self.close()
