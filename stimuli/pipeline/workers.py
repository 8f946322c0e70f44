"""Render clips on worker processes, one clip per task, keeping each worker on one character.

:func:`~.build.build_clips` hands every clip it has to render to :func:`run_tasks`. A clip's
frames are drawn in numpy under the GIL, so threads cannot share the drawing: each worker is a
process. Every clip is a pure function of its spec, so its bytes do not depend on which worker
drew it or in what order (the encoder runs single-threaded, :mod:`~.video`).

Notes
-----
- **Affinity.** Each task carries a key (the build uses model, character and renderer). An idle
  worker gets the next clip of the key it worked on last, else of the key with the most clips
  left per worker on it. A worker builds a character's mesh and its remembered lid states once
  and keeps using them, instead of every worker building every character; the workers still
  share the last key's clips, so none stands idle while clips are left.
- Workers are forked where the platform can (Linux): they start in milliseconds and inherit
  the fitted models the build process already holds. Elsewhere they are spawned. Each runs
  numpy's BLAS on one thread (as ffmpeg), so N workers use N cores and no more.
- A clip that raises is reported with its stimulus id and the others still render; the
  exception keeps its type when it is a ``ValueError`` or ``RuntimeError`` (the command line
  prints those without a traceback), anything else becomes a ``RuntimeError`` naming the type.
- A worker that dies (killed, out of memory, a crash) fails the clip it was rendering, with its
  exit status; the other workers go on. When none is left, the remaining clips are reported
  as not built. Nothing waits on a dead process.
- Workers ignore SIGINT: Ctrl-C stops the build process, which ends its workers. A worker whose
  build process is gone exits by itself.

Examples
--------
>>> run_tasks([("a", "k", (2,)), ("b", "k", (-3,))], abs, jobs=1, on_result=print)
2
3
"""

from __future__ import annotations

import multiprocessing
import os
import pickle
import signal
import threading
import time
from collections import deque
from collections.abc import Callable, Hashable, Sequence
from dataclasses import dataclass, field
from multiprocessing.connection import Connection, wait
from typing import Any

Task = tuple[str, Hashable, tuple[Any, ...]]
"""A stimulus id, its affinity key and the arguments of the render function for it."""


def default_jobs() -> int:
    """The number of cores this process may run on (its CPU affinity, else the CPU count)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on Linux
        return max(1, os.cpu_count() or 1)


def named(stimulus: str, exc: BaseException) -> Exception:
    """``exc`` as an exception whose message names ``stimulus`` (kept as is when it does)."""
    message = str(exc)
    if repr(stimulus) in message and isinstance(exc, ValueError | RuntimeError):
        return exc
    if type(exc) in (ValueError, RuntimeError):
        return type(exc)(f"stimulus {stimulus!r}: {message}")
    return RuntimeError(f"stimulus {stimulus!r}: {type(exc).__name__}: {message}")


def _raise(failures: list[tuple[str, BaseException]], total: int) -> None:
    stimulus, first = failures[0]
    error = named(stimulus, first)
    if len(failures) > 1:
        others = ", ".join(repr(s) for s, _ in failures[1:6])
        more = " …" if len(failures) > 6 else ""
        kind = ValueError if isinstance(error, ValueError) else RuntimeError
        error = kind(f"{error} (and {len(failures) - 1} more of {total}: {others}{more})")
    raise error from first


def _watch_parent(parent: int) -> None:
    while os.getppid() == parent:
        time.sleep(1.0)
    os._exit(1)  # the build process is gone: nobody will collect this worker's clips


def _terminated(*_: object) -> None:
    raise SystemExit(1)  # unwinds the clip being rendered, so it removes its partial file


def prepare_worker(parent: int) -> None:
    """Set this process up as a render worker of process ``parent`` (see Notes).

    numpy's BLAS runs on one thread, SIGINT is ignored, SIGTERM unwinds the clip being rendered
    (so it removes its temporary files), and the process exits once ``parent`` is gone.
    """
    from threadpoolctl import threadpool_limits

    # One worker per core: numpy's BLAS would start a thread per core in every worker, and
    # OpenBLAS threads spin while they wait, which halved a 2-core mesh build's speed.
    threadpool_limits(1)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, _terminated)
    threading.Thread(target=_watch_parent, args=(parent,), daemon=True).start()


def _worker(conn: Connection, fn: Callable[..., Any], parent: int) -> None:
    prepare_worker(parent)
    while (message := conn.recv()) is not None:
        index, args = message
        try:
            reply = (index, True, fn(*args))
        except Exception as exc:  # sent back; the build reports it with the stimulus
            reply = (index, False, exc)
        try:
            conn.send(reply)
        except (pickle.PicklingError, TypeError, AttributeError) as exc:
            conn.send((index, False, RuntimeError(f"{type(exc).__name__}: {exc}")))


@dataclass
class _Worker:
    process: Any
    conn: Connection
    key: Hashable = None
    task: int | None = None  # the index of the clip it is rendering (-1: it could not be sent)


@dataclass
class _Queue:
    """Clips not yet handed out, by affinity key (in first-seen order)."""

    left: dict[Hashable, deque[int]] = field(default_factory=dict)
    on: dict[Hashable, int] = field(default_factory=dict)  # workers whose last key it is

    def take(self, worker: _Worker) -> int | None:
        if worker.key in self.left and self.left[worker.key]:
            return self.left[worker.key].popleft()
        keys = [k for k, q in self.left.items() if q]
        if not keys:
            return None
        key = max(keys, key=lambda k: len(self.left[k]) / (1 + self.on.get(k, 0)))
        if worker.key in self.on:
            self.on[worker.key] -= 1
        self.on[key] = self.on.get(key, 0) + 1
        worker.key = key
        return self.left[key].popleft()


def _exit_status(code: int | None) -> str:
    if code is not None and code < 0:
        try:
            return f"killed by signal {-code} ({signal.Signals(-code).name})"
        except ValueError:
            return f"killed by signal {-code}"
    return f"exit code {code}"


def run_tasks(
    tasks: Sequence[Task],
    fn: Callable[..., Any],
    *,
    jobs: int,
    on_result: Callable[[Any], None],
) -> None:
    """Run ``fn(*args)`` for every task on ``jobs`` processes (in this process if 1).

    ``on_result`` is called in this process with each result as it arrives. Every task runs
    even when some fail; then the first failure is raised, naming its stimulus and counting the
    others.

    Raises
    ------
    ValueError, RuntimeError
        The first failing task's error, its message naming the stimulus (for a worker that
        died: its exit status).
    """
    failures: list[tuple[str, BaseException]] = []
    if jobs <= 1 or len(tasks) <= 1:
        for stimulus, _, args in tasks:
            try:
                result = fn(*args)
            except Exception as exc:  # keep rendering the others; raised below
                failures.append((stimulus, exc))
                continue
            on_result(result)
        if failures:
            _raise(failures, len(tasks))
        return
    queue = _Queue()
    for index, (_, key, _) in enumerate(tasks):
        queue.left.setdefault(key, deque()).append(index)
    ctx = multiprocessing.get_context(
        "fork" if "fork" in multiprocessing.get_all_start_methods() else "spawn"
    )
    workers: list[_Worker] = []
    try:
        for _ in range(min(jobs, len(tasks))):
            mine, theirs = ctx.Pipe()
            process = ctx.Process(target=_worker, args=(theirs, fn, os.getpid()), daemon=True)
            process.start()
            theirs.close()
            workers.append(_Worker(process, mine))
        for worker in workers:
            _hand_out(worker, queue, tasks)
        while busy := [w for w in workers if w.task is not None]:
            ready = set(wait([w.conn for w in busy] + [w.process.sentinel for w in busy]))
            for worker in busy:
                if worker.conn in ready or worker.conn.poll():
                    try:
                        index, ok, value = worker.conn.recv()
                    except (EOFError, OSError):
                        pass  # it died; its sentinel says so below
                    else:
                        worker.task = None
                        if ok:
                            on_result(value)
                        else:
                            failures.append((tasks[index][0], value))
                        _hand_out(worker, queue, tasks)
                        continue
                if worker.process.sentinel in ready or not worker.process.is_alive():
                    worker.process.join()
                    workers.remove(worker)
                    if worker.task == -1:
                        continue  # it had not started a clip
                    status = _exit_status(worker.process.exitcode)
                    failures.append(
                        (
                            tasks[worker.task][0],
                            RuntimeError(
                                f"stimulus {tasks[worker.task][0]!r}: the worker process "
                                f"rendering it died ({status}; out of memory?)"
                            ),
                        )
                    )
        unbuilt = [tasks[i][0] for q in queue.left.values() for i in q]
        if unbuilt:
            failures.append(
                (
                    unbuilt[0],
                    RuntimeError(
                        f"{len(unbuilt)} clips were not built: no worker process was left "
                        f"(first: {unbuilt[0]!r})"
                    ),
                )
            )
    finally:
        _stop(workers)
    if failures:
        _raise(failures, len(tasks))


def _hand_out(worker: _Worker, queue: _Queue, tasks: Sequence[Task]) -> None:
    index = queue.take(worker)
    if index is None:
        return
    worker.task = index
    try:
        worker.conn.send((index, tasks[index][2]))
    except OSError:  # it died between two clips: the clip goes back, its sentinel is ready
        queue.left[worker.key].appendleft(index)
        worker.task = -1


def _stop(workers: list[_Worker]) -> None:
    """Idle workers are told to exit; busy ones (only after an error here) are terminated."""
    for worker in workers:
        if worker.task is None:
            try:
                worker.conn.send(None)
            except OSError:
                pass
        else:
            worker.process.terminate()
    for worker in workers:
        worker.process.join(timeout=10)
        if worker.process.is_alive():
            worker.process.kill()
            worker.process.join()
        worker.conn.close()
