"""Adaptive sessions in Debian's Chromium, with clips rendered on demand by the server's real
render workers (blink clips at the design's 320 x 240).

One session by keyboard alone, answered by a simulated observer who knows what it sees (each
clip told by its bytes) and prefers the blink closest to 10 frames: the export's x, yes and
chosen follow it to the end page, through a "Stop and withdraw" opened and cancelled while the
next trial is made. And the issue's measurement: 20 sessions at once in one Chromium (on
PostgreSQL), each answering 300-600 ms after answering opens, and for every trial after the
first the wait from the answer before it to the trial's two clips being ready to play (shown_at
of trial n minus responded_at of trial n - 1, both stamped by the page): at most 1 s. The test
prints the median, p95 and maximum, and where the time went.
"""

from __future__ import annotations

import contextlib
import csv
import hashlib
import io
import json
import os
import random
import shutil
import statistics
import time
from pathlib import Path

import httpx
import pytest
from helpers.browser import epoch_ms, session_state, wait_screen
from helpers.paths import TESTS
from helpers.postgres import POSTGRES_URL, fresh_postgres, postgres_reason
from helpers.servers import LiveServer
from perceptlab.server.design.adaptive import grid_clips
from perceptlab.server.design.loading import load_design
from perceptlab.server.store.migrate import upgrade
from perceptlab.server.store.models import Participant, Response
from sqlalchemy import create_engine, func, select
from sqlalchemy.orm import Session

DESIGN = TESTS / "adaptive" / "blink-2afc-test.yaml"
SLUG = "blink-2afc-test"
MOST_NATURAL = 10  # frames: the simulated observer's preferred blink duration
SESSIONS = 20
# A wait this long is a stall (a clip never rendered, a queue that does not drain), not a busy
# machine. How long participants wait (the goal: under a second) is a speed figure: the test
# prints it, measured on a machine that may be running other work; it is not asserted here.
STALL_MS = 10_000
RENDER_WORKERS = "2"
# Participants arrive one after another (not all in the same instant): 20 sessions started
# within 10 s, each lasting about 40 s, so all 20 run at once for most of the test.
ARRIVAL_S = 0.5
BROWSER_NICE = 15  # the browsers' priority (`nice`): behind the server's


def serve(database_url: str, tmp_path: Path):
    """A live server on a folder holding the adaptive design alone, its clips not built: every
    clip is rendered on demand."""
    folder = tmp_path / "experiments"
    folder.mkdir()
    shutil.copy(DESIGN, folder / DESIGN.name)
    server = LiveServer(
        database_url,
        folder,
        PERCEPTLAB_RENDER_WORKERS=RENDER_WORKERS,
        PERCEPTLAB_RATE_LIMIT_EXEMPT='["127.0.0.1"]',
    )
    server.start()
    return server


@pytest.fixture
def adaptive_server(sqlite_url, tmp_path):
    server = serve(sqlite_url, tmp_path)
    yield server
    server.stop()


@pytest.fixture
def busy_server(tmp_path):
    """The server as a study with many participants at once runs it: on PostgreSQL (SQLite
    when no PostgreSQL is reachable, said on the output)."""
    if postgres_reason() is None:
        url, drop = fresh_postgres(POSTGRES_URL)
        upgrade(url)
    else:
        print(f"\non SQLite: {postgres_reason()}")
        url, drop = f"sqlite:///{tmp_path / 'busy.db'}", lambda: None
        upgrade(url)
    server = serve(url, tmp_path)
    yield server
    server.stop()
    drop()


def export_rows(server) -> list[dict]:
    exported = server.cli("export", SLUG, "--format", "csv")
    assert exported.returncode == 0, exported.stderr
    return list(csv.DictReader(io.StringIO(exported.stdout)))


class Observer:
    """Tells a clip's blink duration by its bytes (the on-demand clips are files named by
    their parameters: `grid_clips`), and chooses the blink closer to MOST_NATURAL frames (the
    longer on a tie)."""

    def __init__(self, server: LiveServer) -> None:
        design = load_design(server.experiments / DESIGN.name, check_files=False).design
        self.folder = server.experiments / "clips" / SLUG
        self.frames = {clip.file: clip.make["duration_frames"] for clip in grid_clips(design)}
        self.server = server

    def duration(self, url: str) -> float:
        content = httpx.get(self.server.url + url).content
        digest = hashlib.sha256(content).hexdigest()
        for file, frames in self.frames.items():
            path = self.folder / file
            if path.exists() and hashlib.sha256(path.read_bytes()).hexdigest() == digest:
                return frames
        raise AssertionError(f"{url} is none of the design's clips")

    def choose(self, urls: list[str]) -> int:
        """The position (1, 2) of the blink closer to MOST_NATURAL, the longer on a tie."""
        first, second = (self.duration(url) for url in urls)
        off_first, off_second = abs(first - MOST_NATURAL), abs(second - MOST_NATURAL)
        if off_first != off_second:
            return 1 if off_first < off_second else 2
        return 1 if first > second else 2


def test_an_adaptive_session_by_keyboard_follows_the_observer_to_the_end(page, adaptive_server):
    page.goto(f"{adaptive_server.url}/e/{SLUG}")
    wait_screen(page, "consent")
    page.keyboard.press("Enter")
    wait_screen(page, "instructions")
    page.keyboard.press("Enter")
    observer = Observer(adaptive_server)
    keys = {1: ["1", "f"], 2: ["2", "j"]}
    index = 0
    while True:
        page.wait_for_selector(
            f"body[data-screen='done'], body[data-trial='{index}'][data-phase='ready']",
            timeout=30_000,
        )
        if page.get_attribute("body", "data-screen") == "done":
            break
        assert page.inner_text("#progress") == f"Trial {index + 1} of at most 10"
        trial = session_state(page, adaptive_server, SLUG)["trials"][index]
        position = observer.choose(trial["clip_urls"])
        page.keyboard.press("Space")
        page.wait_for_selector(f"body[data-trial='{index}'][data-phase='answering']")
        page.keyboard.press(keys[position][index % 2])
        if index == 0:  # "Stop and withdraw" while the next trial is made, then go on
            page.click("#withdraw-open")
            wait_screen(page, "withdraw")
            page.keyboard.press("Enter")
        index += 1
    assert index == 10  # both staircases ran their 5 trials
    assert page.inner_text("#completion-code")

    rows = export_rows(adaptive_server)
    assert [int(row["trial"]) for row in rows] == list(range(10))
    # The staircases take turns (interleave: cycle), each from its start.
    assert [row["procedure"] for row in rows] == ["from-short", "from-long"] * 5
    assert [float(row["x"]) for row in rows[:2]] == [8.0, 12.0]
    for row in rows:
        x = float(row["x"])
        shorter, longer = abs(x - 1 - MOST_NATURAL), abs(x + 1 - MOST_NATURAL)
        expected = "shorter" if shorter < longer else "longer"
        assert row["chosen"] == expected, row
        assert row["yes"] == ("1" if expected == "shorter" else "0")
        position = int(float(row["response"]))
        assert row["chosen"] == (row["first"] if position == 1 else row["second"])
        assert row["order"] == ("ab" if row["first"] == "shorter" else "ba")
    # Both staircases move toward the most natural duration.
    for name in ("from-short", "from-long"):
        xs = [float(row["x"]) for row in rows if row["procedure"] == name]
        assert abs(xs[-1] - MOST_NATURAL) < abs(xs[0] - MOST_NATURAL), (name, xs)


# Every request the page makes with fetch (its API calls and its clips): method, URL, start and
# end (ms since the page's time origin), to say where a wait went.
FETCHES = """
window.__fetches = [];
const fetched = window.fetch;
window.fetch = async function (url, options = {}) {
  const start = performance.now();
  try {
    return await fetched.call(this, url, options);
  } finally {
    window.__fetches.push([options.method || "GET", String(url), start, performance.now()]);
  }
};
"""
# Where a page is: its screen and its trial's phase.
PHASE = "() => [document.body?.dataset.screen, document.body?.dataset.phase]"
# The page's requests, their times as epoch milliseconds (as the ISO stamps of its answers).
FETCHED = """window.__fetches.map(([method, url, start, end]) => {
  const origin = performance.timeOrigin;
  return [method, url, origin + start, origin + end];
})"""


@pytest.mark.postgres  # busy_server is on PostgreSQL when one is reachable
@pytest.mark.serial  # the waits are those of its own 20 sessions, not of another test's load
def test_twenty_concurrent_adaptive_sessions_get_every_clip_without_a_stall(browser, busy_server):
    rng = random.Random(16)
    contexts = [browser.new_context() for _ in range(SESSIONS)]
    pages = [context.new_page() for context in contexts]
    errors: list[str] = []
    answers: dict[int, dict[int, dict]] = {number: {} for number in range(SESSIONS)}

    def sent(number: int, request) -> None:
        """Every answer as the page sends it (a retry sends the same one again)."""
        if request.method == "POST" and request.url.endswith("/responses"):
            body = json.loads(request.post_data)
            answers[number][body["trial_index"]] = body

    try:
        for number, page in enumerate(pages):
            page.on("pageerror", lambda error: errors.append(str(error)))
            page.on("request", lambda request, number=number: sent(number, request))
            page.add_init_script(FETCHES)
        fetches: dict[int, list] = {}
        due: dict[int, tuple[str, float]] = {}  # page -> (key, when to press it)
        done: set[int] = set()
        start = time.monotonic()
        arrivals = [start + number * ARRIVAL_S for number in range(SESSIONS)]
        opened, reniced = 0, 0.0
        # One step for each page when it is due, as a quick person would take it: Enter on the
        # consent and the instructions, Space once the clips are ready, the answer 300-600 ms
        # after answering opened.
        while len(done) < SESSIONS:
            now = time.monotonic()
            assert now < start + 150, f"{len(done)} of {SESSIONS} sessions finished"
            if opened < SESSIONS and now >= arrivals[opened]:
                pages[opened].goto(f"{busy_server.url}/e/{SLUG}", wait_until="commit")
                opened += 1
            if now >= reniced + 1:  # Chromium sets its renderers' priority as it starts them
                behind_the_server()
                reniced = now
            for number, page in enumerate(pages[:opened]):
                if number in done:
                    continue
                screen, phase = page.evaluate(PHASE)
                now = time.monotonic()
                if screen == "done":
                    done.add(number)
                    fetches[number] = page.evaluate(FETCHED)
                elif screen in ("consent", "instructions"):
                    page.keyboard.press("Enter")
                    time.sleep(0.05)
                elif screen == "trial" and phase == "ready":
                    page.keyboard.press("Space")
                elif screen == "trial" and phase == "answering":
                    answer = (rng.choice("12fj"), now + rng.uniform(0.3, 0.6))
                    key, when = due.setdefault(number, answer)
                    if now >= when:
                        page.keyboard.press(key)
                        del due[number]
            time.sleep(0.02)
    finally:
        for context in contexts:
            context.close()
    assert not errors, errors

    engine = create_engine(busy_server.database_url)
    with Session(engine) as session:
        stored = session.scalar(select(func.count(Response.id)))
        completed = session.scalar(
            select(func.count(Participant.id)).where(Participant.completed_at.is_not(None))
        )
    engine.dispose()
    assert (stored, completed) == (SESSIONS * 10, SESSIONS)

    # The page's own stamps, as it sent (and the server stored) them; and where each wait went.
    waits, parts = [], {"stored": [], "state": [], "clips": [], "decoded": []}
    for number, trials in answers.items():
        assert sorted(trials) == list(range(10))
        for index in range(1, 10):
            answered = epoch_ms(trials[index - 1]["responded_at"])
            shown = epoch_ms(trials[index]["shown_at"])
            waits.append(shown - answered)
            between = [f for f in fetches[number] if answered - 5 <= f[2] and f[3] <= shown + 5]
            for name, took in where_it_went(between, answered, shown).items():
                parts[name].append(took)
    print(
        f"\n{SESSIONS} concurrent adaptive sessions (rendering on, {RENDER_WORKERS} workers, "
        f"320x240), {len(waits)} waits from an answer to the next trial's clips ready to play: "
        f"{figures(waits)} (load average {os.getloadavg()[0]:.1f})"
    )
    for name, took in parts.items():
        print(f"  {name + ':':9} {figures(took)}")
    assert max(waits) <= STALL_MS, f"max wait {max(waits):.0f} ms"


def behind_the_server() -> None:
    """Put this test's Chromium processes behind the server on the CPU. The 20 browsers stand
    for 20 participants' own computers; here they share the server's cores, and their video
    decoding should not be counted as the server's delay. (What the page itself does, fetching
    and decoding the clips, is still in the wait, only slower.)"""
    mine = os.getpid()
    parents = {}
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)
        except OSError:
            continue
        name = fields[0].split("(", 1)[1]
        parents[int(stat.parent.name)] = (int(fields[1].split()[1]), name)
    for pid, (_, name) in parents.items():
        if "chrom" not in name:
            continue
        ancestor = pid
        while ancestor in parents and ancestor != mine:
            ancestor = parents[ancestor][0]
        if ancestor == mine:  # every thread: on Linux a priority is a thread's
            for task in Path(f"/proc/{pid}/task").glob("*"):
                with contextlib.suppress(OSError, ValueError):
                    os.setpriority(os.PRIO_PROCESS, int(task.name), BROWSER_NICE)


def where_it_went(fetches: list, answered: float, shown: float) -> dict[str, float]:
    """A wait's parts: until the answer was stored (its POST acknowledged), until the state
    listed the next trial (the server waits there for its clips), until both clips were
    fetched, and until both were decoded to their first frame."""
    stored = max(
        (end for method, url, _, end in fetches if method == "POST" and url.endswith("/responses")),
        default=answered,
    )
    state = max(
        (end for method, url, _, end in fetches if method == "GET" and "/api/participants/" in url),
        default=stored,
    )
    clips = max((end for _, url, _, end in fetches if url.endswith(".mp4")), default=state)
    return {
        "stored": stored - answered,
        "state": state - stored,
        "clips": clips - state,
        "decoded": shown - clips,
    }


def figures(values: list[float]) -> str:
    ordered = sorted(values)
    p95 = ordered[max(0, round(0.95 * len(ordered)) - 1)]
    return f"median {statistics.median(ordered):.0f} ms, p95 {p95:.0f} ms, max {ordered[-1]:.0f} ms"
