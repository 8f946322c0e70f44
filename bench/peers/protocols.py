"""What each platform's participant page sends, as one simulated participant of bench/peers.py.

Each protocol is an async function `(client, gate)` that starts one participant and answers its
48 trials with no think time. Each step (the start, a trial, the completion) goes through the
`gate`: it waits while its platform's round is not on (so a participant in the middle of its
trials goes on in the platform's next round, as participants of a running study do), and
counts into the round it ran in: the latency (ms) of the start and of every trial, and the
trials the server acknowledged as stored. A trial's latency is the time of the requests its
page sends for it, one after another, as a browser would.

- perceptlab (web/static): the page (/e/{slug}) and the start (POST /api/e/{slug}/participants;
  the page's heartbeat beats first 20 s later); per trial, the answer carrying the `played`
  event of the clip's end (the outbox holds the event for the answer: one request;
  `events=False` leaves the event out); the completion after the last.
- psiTurk 3.3.1 (psiturk.js, psiturk/experiment.py): the ad, the consent, /exp (which creates the
  participant), the task data's fetch (GET /sync/<uniqueid>), startTask's save and /inexp; per
  trial `recordTrialData` then `saveData`, i.e. a PUT of the whole task data (every trial so
  far) to /sync/<uniqueid>, which is how a psiTurk page stores a trial as it is answered; the
  completion (/complete) after the last.
- oTree 6: the join link all participants share, /join/<code> (its redirects to the first page);
  per trial the page's form submitted (POST, one IntegerField) and the next page it redirects
  to (GET, rendered). Every oTree page opens a websocket (`/auto_advance`, its
  page-websocket-redirect.js) while it is shown: opened once the page is in, closed as its form
  is submitted (`socket=False` leaves it out).
"""

from __future__ import annotations

import asyncio
import html
import re
import time
import uuid
from collections.abc import Callable
from dataclasses import dataclass, field
from datetime import UTC, datetime

import httpx
from websockets.asyncio.client import ClientConnection, connect

TRIALS = 48
SLUG = "load-48"
# A desktop browser: psiTurk's ad refuses some user agents, and the same header for everyone.
USER_AGENT = (
    "Mozilla/5.0 (X11; Linux x86_64) AppleWebKit/537.36 (KHTML, like Gecko) "
    "Chrome/131.0.0.0 Safari/537.36"
)


@dataclass
class Tally:
    """One round's figures for one platform."""

    starts_ms: list[float] = field(default_factory=list)
    trials_ms: list[float] = field(default_factory=list)
    stored: int = 0  # trials acknowledged by the server
    participants: int = 0
    completed: int = 0


class Gate:
    """A platform's turn: steps enter while it is open and count into its round's tally; once it
    closes, `idle` is set when the steps in flight have ended."""

    def __init__(self) -> None:
        self.open = asyncio.Event()
        self.idle = asyncio.Event()
        self.idle.set()
        self.busy = 0
        self.tally = Tally()

    async def __aenter__(self) -> Tally:
        await self.open.wait()
        self.busy += 1
        self.idle.clear()
        return self.tally

    async def __aexit__(self, *_exc: object) -> None:
        self.busy -= 1
        if self.busy == 0:
            self.idle.set()


class Refused(RuntimeError):
    """A reply the real page would not go on from."""


def _check(reply: httpx.Response, what: str) -> httpx.Response:
    if reply.status_code >= 400:
        raise Refused(f"{what}: HTTP {reply.status_code} {reply.text[:300]}")
    return reply


def _now() -> str:
    return datetime.now(UTC).isoformat().replace("+00:00", "Z")


def _since(started: float) -> float:
    return (time.perf_counter() - started) * 1000


async def perceptlab(client: httpx.AsyncClient, gate: Gate, events: bool = True) -> None:
    async with gate as tally:
        started = time.perf_counter()
        _check(await client.get(f"/e/{SLUG}"), "page")
        body = {"client_id": uuid.uuid4().hex, "resume_secret": uuid.uuid4().hex * 2}
        reply = await client.post(f"/api/e/{SLUG}/participants", json=body)
        state = _check(reply, "start").json()
        token = state["token"]
        tally.starts_ms.append(_since(started))
        tally.participants += 1
    for trial in sorted(state["trials"], key=lambda each: each["index"]):
        index = trial["index"]
        event = {"kind": "played", "detail": {"plays": 1}, "trial_index": index}
        answer = {
            "trial_index": index,
            "value": 50.0,
            "rt_ms": 812.5,
            "plays": 1,
            "idempotency_key": uuid.uuid4().hex,
            "play_delay_ms": 41.0,
            "dropped_frames": 0,
        }
        async with gate as tally:
            started = time.perf_counter()
            if events:
                answer["events"] = [event | {"client_time": _now()}]
            answer |= {"shown_at": _now(), "rating_enabled_at": _now(), "responded_at": _now()}
            reply = await client.post(f"/api/participants/{token}/responses", json=answer)
            if _check(reply, "answer").json().get("duplicate"):
                raise Refused(f"answer {index} was taken for a repeat")
            tally.trials_ms.append(_since(started))
            tally.stored += 1
    async with gate as tally:
        _check(await client.post(f"/api/participants/{token}/complete"), "complete")
        tally.completed += 1


async def psiturk(client: httpx.AsyncClient, gate: Gate) -> None:
    worker, assignment = f"W{uuid.uuid4().hex[:13]}", f"A{uuid.uuid4().hex[:29]}"
    ids = {"hitId": "PEERSBENCH", "assignmentId": assignment, "workerId": worker, "mode": "live"}
    uid = f"{worker}:{assignment}"
    async with gate as tally:
        started = time.perf_counter()
        _check(await client.get("/ad", params=ids), "ad")
        _check(await client.get("/consent", params=ids), "consent")
        page = _check(await client.get("/exp", params=ids), "exp").text
        if f'"{uid}"' not in page:
            raise Refused("/exp did not give the participant's uniqueId")
        task = _check(await client.get(f"/sync/{uid}"), "fetch").json()
        now_ms = int(time.time() * 1000)
        task |= {
            "id": uid,
            "currenttrial": 0,
            "data": [],
            "questiondata": {},
            "eventdata": [
                {"eventtype": "initialized", "value": None, "timestamp": now_ms, "interval": 0},
                {
                    "eventtype": "window_resize",
                    "value": [1280, 800],
                    "timestamp": now_ms,
                    "interval": 0,
                },
            ],  # fmt: skip
            "useragent": USER_AGENT,
            "mode": "live",
        }
        _check(await client.put(f"/sync/{uid}", json=task), "save")  # startTask: saveData, inexp
        _check(await client.post("/inexp", data={"uniqueId": uid}), "inexp")
        tally.starts_ms.append(_since(started))
        tally.participants += 1
    for index in range(TRIALS):
        async with gate as tally:
            started = time.perf_counter()
            trialdata = {
                "phase": "TEST",
                "trial_index": index,
                "stimulus": "posed.mp4",
                "rating": 50,
                "rt": 812.5,
                "plays": 1,
            }
            task["data"].append(
                {
                    "uniqueid": uid,
                    "current_trial": task["currenttrial"],
                    "dateTime": int(time.time() * 1000),
                    "trialdata": trialdata,
                }
            )
            task["currenttrial"] += 1
            _check(await client.put(f"/sync/{uid}", json=task), "save")
            tally.trials_ms.append(_since(started))
            tally.stored += 1
    async with gate as tally:
        params = {"uniqueId": uid, "mode": "live"}
        _check(await client.get("/complete", params=params), "complete")
        tally.completed += 1


SOCKET_URL = re.compile(r'data-socket-url="([^"]+)"')


async def _page_socket(page: httpx.Response) -> ClientConnection:
    """The page's auto-advance websocket, open (as its script opens it once the page is in)."""
    found = SOCKET_URL.search(page.text)
    if found is None:
        raise Refused(f"{page.url.path}: no auto-advance socket in the page")
    base = f"ws://{page.url.host}:{page.url.port}"
    return await connect(base + html.unescape(found.group(1)))


async def otree(
    client: httpx.AsyncClient, gate: Gate, join_code: Callable[[], str], socket: bool = True
) -> None:
    async with gate as tally:
        started = time.perf_counter()
        page = _check(await client.get(f"/join/{join_code()}", follow_redirects=True), "join")
        if "/ratings/Rate/1" not in page.url.path:
            raise Refused(f"/join led to {page.url} (no participant left to join?)")
        shown = await _page_socket(page) if socket else None
        tally.starts_ms.append(_since(started))
        tally.participants += 1
    try:
        for index in range(TRIALS):
            async with gate as tally:
                started = time.perf_counter()
                reply = await client.post(
                    page.url.path, data={"rating": "50"}, follow_redirects=True
                )
                page = _check(reply, "submit")
                if shown is not None:  # the browser has left the page: its socket closes
                    await shown.close()
                    shown = None
                last = index + 1 == TRIALS
                following = "/OutOfRange" if last else f"/ratings/Rate/{index + 2}"
                if following not in page.url.path:  # a form refused is the same page again
                    raise Refused(f"round {index + 1}: the submit led to {page.url}")
                if socket and not last:
                    shown = await _page_socket(page)
                tally.trials_ms.append(_since(started))
                tally.stored += 1
                tally.completed += last
    finally:
        if shown is not None:
            await shown.close()
