"""Simulated participants: bots that take part through the same HTTP API as the browser.

Each bot starts a session with a random client id (and, on a panel design, made-up ids of the
panel's format: `bot_panels.py`), answers every trial in order and completes.
Every response carries one idempotency key for all its attempts, and is retried (connection
errors, timeouts, 408/429 and 5xx) until the server acknowledges it or the deadline passes, so a
server that is killed and restarted mid-run loses nothing and stores nothing twice.

Without a `simulate:` model, ratings are seeded random values valid for the scale of the
participant's own design version (the page config at `GET /api/e/{slug}/config`, or
`GET /api/participants/{token}/config` when a resumed session is on another version). With one
(the design file: `--design`, or the experiments folder's design of the slug), each bot rates
like a person: from the model of `planning/simulated_ratings.py`, its own random intercept plus
residual noise. Trials hide their levels from the participant API, so a bot recognises each clip
as a person does, by its content: a clip's published name is the hash of its bytes, which the
bot matches against the design's clip files. A catch trial gets its instructed answer. A choice
trial's two clips are recognised the same way (`planning/simulated_choices.py`: which procedure's
alternatives at which x, or which stimuli of a pair) and the bot chooses a position, 1 or 2,
from the choice model of `simulate:` (an observer's psychometric function, Bradley-Terry
worths), or at random without one. An adaptive session's trials are created one at a time:
the bot asks for the session again after each answer, until no new trial comes.

Every bot reports playback as the page does (when the trial appeared, when the clip ended and
the rating opened, when it answered), so the analysis's "rated a clip that had not played to its
end" keeps it; with `realtime` it also waits each clip's length. Its sessions are marked
`simulated` (left out of the dashboard's timing). A busy server's Retry-After (503 or 429) is
honoured, as the participant's page does.
"""

from __future__ import annotations

import asyncio
import random
import statistics
import time
from dataclasses import dataclass, field
from datetime import UTC, datetime, timedelta
from pathlib import Path
from typing import Any

import httpx
from perceptlab.server.planning.bot_panels import panel_ids, study_ids

_RETRY_STATUS = {408, 429}
_MAX_BACKOFF_S = 1.0


class Refused(RuntimeError):
    """The server answered with a 4xx that no retry can change."""


class DeadlineReached(RuntimeError):
    pass


@dataclass
class Run:
    """What the bots of one run share: the client, the deadline and the tallies."""

    client: httpx.AsyncClient
    slug: str
    think_ms: float
    deadline: float
    completed: int = 0
    stopped: int = 0  # left at `stop_at`, a measuring window's end, without completing
    stop_at: float | None = None
    started: float = 0.0
    sent: int = 0
    acknowledged: int = 0
    retries: int = 0
    errors: list[str] = field(default_factory=list)
    latencies_ms: list[float] = field(default_factory=list)
    records: list[dict[str, Any]] = field(default_factory=list)
    # by version number: the page config's `scale` and `scales` (None for one scale)
    scales: dict[int, tuple[dict[str, Any], list[dict[str, Any]] | None]] = field(
        default_factory=dict
    )
    clips: dict[str, Seen] = field(default_factory=dict)  # by published name (with a model)
    model: Any = None  # simulated_ratings.RatingModel, or None: random ratings
    choices: Any = None  # simulated_choices.ChoiceClips of a choice design (with its file)
    chooser: Any = None  # simulated_choices.ChoiceModel, or None: random choices
    realtime: bool = False
    config: dict[str, Any] = field(default_factory=dict)  # the page config: the panel's params
    study: dict[str, str] = field(default_factory=dict)  # the panel's ids of the study itself


@dataclass(frozen=True)
class Seen:
    """What a bot recognises in a clip: its levels, its length, a catch trial's answer."""

    levels: dict[str, str]
    seconds: float
    answer: int | float | None = None


def recognised_clips(design, clip_dir: Path) -> dict[str, Seen]:
    """The design's clips by published name (the hash of their bytes), as a bot sees them."""
    from perceptlab.server.catalog.clips import ClipLibrary

    library = ClipLibrary(clip_dir)
    seen: dict[str, Seen] = {}
    for stimulus in design.every_stimulus:  # a file shown for two stimuli: the first's levels
        clip = library.current(stimulus.file)
        if clip is not None and clip.name not in seen:
            answer = getattr(stimulus, "answer", None)
            seen[clip.name] = Seen(dict(stimulus.levels), clip.seconds or 0.0, answer)
    return seen


async def simulate(
    url: str,
    slug: str,
    participants: int,
    concurrency: int,
    think_ms: float = 0,
    deadline_s: float = 600,
    seed: int | None = None,
    keep_records: bool = False,
    ramp_s: float = 0,
    design_file: Path | None = None,
    realtime: bool = False,
    stop_after_s: float | None = None,
) -> dict[str, Any]:
    """Run `participants` bots, at most `concurrency` at a time; return the JSON summary.

    With `keep_records`, the summary also lists every acknowledged response (`token`,
    `trial_index`, `value`, `idempotency_key`, `latency_ms` with retries, and `sent_s`) so a caller
    can check them against the database. With `ramp_s`, each bot arrives at a random moment
    within the first `ramp_s` seconds, as participants of a study do, instead of all at once.
    A `design_file` with a `simulate:` section makes the bots rate from its model.
    With `stop_after_s`, the run ends then: each bot leaves before its next answer (counted as
    `stopped`, not as an error), so a load benchmark can measure a window of steady state.
    """
    if participants < 0 or concurrency < 1:
        raise ValueError("participants must be >= 0 and concurrency >= 1")
    rng = random.Random(seed)
    limits = httpx.Limits(max_connections=concurrency, max_keepalive_connections=concurrency)
    timeout = httpx.Timeout(15.0, connect=5.0)
    async with httpx.AsyncClient(base_url=url, limits=limits, timeout=timeout) as client:
        run = Run(client, slug, think_ms, time.monotonic() + deadline_s, realtime=realtime)
        if design_file is not None:
            _use_model(run, design_file)
        served = (await _request(run, "GET", f"/api/e/{slug}/config")).json()
        run.scales[served["version"]] = (served["scale"], served.get("scales"))
        run.config, run.study = served, study_ids(served, rng)
        gate = asyncio.Semaphore(concurrency)
        seeds = [rng.getrandbits(64) for _ in range(participants)]
        started = time.monotonic()
        run.started, run.stop_at = started, started + stop_after_s if stop_after_s else None
        arrivals = [rng.uniform(0, ramp_s) if ramp_s else 0 for _ in seeds]
        await asyncio.gather(
            *(_bot(run, gate, random.Random(s), at) for s, at in zip(seeds, arrivals, strict=True))
        )
        elapsed = time.monotonic() - started
    return _summary(run, participants, elapsed, keep_records)


def _summary(run: Run, participants: int, elapsed: float, keep_records: bool) -> dict[str, Any]:
    latencies = sorted(run.latencies_ms)
    summary: dict[str, Any] = {
        "participants": participants,
        "completed": run.completed,
        "stopped": run.stopped,
        "responses_sent": run.sent,
        "responses_acknowledged": run.acknowledged,
        "retries": run.retries,
        "errors": run.errors[:50] + ([f"... {len(run.errors) - 50} more"] * (len(run.errors) > 50)),
        "elapsed_s": round(elapsed, 3),
        "responses_per_s": round(run.acknowledged / elapsed, 1) if elapsed > 0 else None,
        "latency_ms": {"p50": _quantile(latencies, 0.5), "p99": _quantile(latencies, 0.99)},
    }
    if keep_records:
        summary["records"] = run.records
    return summary


def _quantile(ordered: list[float], q: float) -> float | None:
    if not ordered:
        return None
    if len(ordered) == 1:
        return round(ordered[0], 2)
    return round(statistics.quantiles(ordered, n=1000, method="inclusive")[int(q * 1000) - 1], 2)


def _use_model(run: Run, design_file: Path) -> None:
    from perceptlab.server.design.loading import load_design
    from perceptlab.server.planning.simulated_ratings import RatingModel

    loaded = load_design(design_file, check_files=False)
    run.clips = recognised_clips(loaded.design, loaded.clip_dir)
    if loaded.design.trial == "choice":
        from perceptlab.server.planning.simulated_choices import ChoiceClips, ChoiceModel

        run.choices = ChoiceClips(loaded.design, loaded.clip_dir)
        if loaded.design.simulate is not None:
            run.chooser = ChoiceModel.of(loaded.design)
    elif loaded.design.simulate is not None:
        run.model = RatingModel.of(loaded.design)


def rating(scale: dict[str, Any], rng: random.Random) -> float:
    """A value the design's scale accepts: an integer 1..points, or a slider step in range."""
    if scale["type"] == "likert":
        return rng.randint(1, int(scale["points"]))
    low, high, step = float(scale["min"]), float(scale["max"]), float(scale.get("step") or 1)
    return min(high, low + step * rng.randint(0, int((high - low) // step)))


async def _bot(run: Run, gate: asyncio.Semaphore, rng: random.Random, arrival: float) -> None:
    if arrival:
        await asyncio.sleep(arrival)
    async with gate:
        try:
            if await _take_part(run, rng):
                run.completed += 1
            else:
                run.stopped += 1
        except (Refused, DeadlineReached) as error:
            run.errors.append(f"{type(error).__name__}: {error}")


def _stopping(run: Run) -> bool:
    return run.stop_at is not None and time.monotonic() >= run.stop_at


async def _take_part(run: Run, rng: random.Random) -> bool:
    """Take part to the end (True), or until the run's stop time (False)."""
    if _stopping(run):
        return False
    # The browser's id and its resume secret: a start retried after a lost reply resumes.
    start = {
        "client_id": f"sim-{rng.getrandbits(96):024x}",
        "resume_secret": f"{rng.getrandbits(192):048x}",
        "simulated": True,
        "panel": panel_ids(run.config, run.study, rng),
    }
    state = (await _request(run, "POST", f"/api/e/{run.slug}/participants", json=start)).json()
    token = state["token"]
    scale, named = await _scale_of(run, token, state["version"])
    done = set(state["answered"])
    model = run.chooser or run.model
    offset = model.participant(rng) if model is not None else 0.0
    trials = [trial for trial in state["trials"] if trial["index"] not in done]
    while trials:
        for trial in trials:
            if run.think_ms:
                await asyncio.sleep(rng.uniform(0.5, 1.5) * run.think_ms / 1000)
            if _stopping(run):
                return False
            if trial.get("clip_urls"):
                from perceptlab.server.planning.simulated_choices import choose

                names = [_name(url) for url in trial["clip_urls"]]
                value, seconds = choose(run.choices, run.chooser, names, offset, rng)
                seen, scales = Seen({}, seconds), None
            else:
                seen = run.clips.get(_name(trial["clip_url"]))
                value = _answer(run, seen, scale, offset, rng)
                # With several scales `value` is the first's; the others get random ratings.
                scales = named and {
                    s["name"]: value if at == 0 else rating(s, rng) for at, s in enumerate(named)
                }
            await _respond(run, token, trial["index"], value, seen, rng, scales)
        trials = await _created(run, token, state)
    await _request(run, "POST", f"/api/participants/{token}/complete")
    return True


async def _created(run: Run, token: str, state: dict[str, Any]) -> list[dict[str, Any]]:
    """An adaptive session's trial created by the last answer, if any (its state waits for
    the trial's clips; a 503 meanwhile is retried); nothing more for any other session."""
    if not state.get("adaptive"):
        return []
    state = (await _request(run, "GET", f"/api/participants/{token}")).json()
    due = state["next_index"]
    return [trial for trial in state["trials"] if trial["index"] == due]


async def _scale_of(
    run: Run, token: str, version: int
) -> tuple[dict[str, Any], list[dict[str, Any]] | None]:
    """The scale (and the several scales, if any) of the participant's version (a resumed
    session may be on an older one)."""
    if version not in run.scales:
        config = (await _request(run, "GET", f"/api/participants/{token}/config")).json()
        run.scales[version] = (config["scale"], config.get("scales"))
    return run.scales[version]


def _name(url: str) -> str:
    return url.rsplit("/", 1)[-1]


def _answer(run: Run, seen: Seen | None, scale: dict, offset: float, rng: random.Random):
    """A catch trial's instructed answer, the model's rating, or (no model) a random one."""
    if seen is not None and seen.answer is not None:
        return seen.answer
    if run.model is not None and seen is not None:
        return run.model.rating(seen.levels, offset, rng)
    return rating(scale, rng)


async def _respond(
    run: Run,
    token: str,
    index: int,
    value: int | float,
    seen: Seen | None,
    rng: random.Random,
    scales: dict[str, int | float] | None = None,
) -> None:
    # Playback as the page reports it: shown, played to its end (the rating opens), answered.
    seconds = seen.seconds if seen is not None else 0.0
    rt_ms = round(rng.uniform(300, 3000), 1)
    delay_ms = round(rng.uniform(20, 80), 1)
    if run.realtime:
        await asyncio.sleep(seconds + (delay_ms + rt_ms) / 1000)
    answered = datetime.now(UTC)
    enabled = answered - timedelta(milliseconds=rt_ms)
    shown = enabled - timedelta(seconds=seconds, milliseconds=delay_ms + rng.uniform(200, 600))
    body = {
        "trial_index": index,
        "value": value,
        "rt_ms": rt_ms,
        "plays": 1,
        "idempotency_key": f"{rng.getrandbits(128):032x}",
        "play_delay_ms": delay_ms,
        "dropped_frames": 0,
        "shown_at": _iso(shown),
        "rating_enabled_at": _iso(enabled),
        "responded_at": _iso(answered),
    }
    if scales:
        body["scales"] = scales
    run.sent += 1
    started = time.monotonic()
    reply = await _request(run, "POST", f"/api/participants/{token}/responses", json=body)
    latency = (time.monotonic() - started) * 1000
    run.latencies_ms.append(latency)
    run.acknowledged += 1
    stored = reply.json()
    run.records.append(
        {
            "token": token,
            "trial_index": index,
            "value": stored["value"],
            "idempotency_key": body["idempotency_key"],
            "latency_ms": round(latency, 2),
            "sent_s": round(started - run.started, 3),  # since the run began
        }
    )


async def _request(run: Run, method: str, path: str, **kwargs: Any) -> httpx.Response:
    """Send until a 2xx; retry what may succeed later, with capped backoff, until the deadline."""
    backoff = 0.05
    while True:
        try:
            reply = await run.client.request(method, path, **kwargs)
        except httpx.TransportError:  # refused, reset or timed out: the server may be restarting
            reply = None
        if reply is not None and reply.is_success:
            return reply
        if reply is not None and reply.status_code < 500 and reply.status_code not in _RETRY_STATUS:
            raise Refused(f"{method} {path}: HTTP {reply.status_code} {reply.text[:300]}")
        wait = _retry_after(reply) or backoff * random.uniform(0.5, 1.0)
        if time.monotonic() + wait > run.deadline:
            status = reply.status_code if reply is not None else "no connection"
            raise DeadlineReached(f"{method} {path}: still {status} at the deadline")
        run.retries += 1
        await asyncio.sleep(wait)
        backoff = min(backoff * 2, _MAX_BACKOFF_S)


def _iso(moment: datetime) -> str:
    return moment.isoformat(timespec="milliseconds").replace("+00:00", "Z")


def _retry_after(reply: httpx.Response | None) -> float | None:
    """The wait a busy server asked for (Retry-After in seconds), capped at a minute."""
    header = reply.headers.get("Retry-After") if reply is not None else None
    try:
        return min(60.0, max(0.0, float(header))) if header else None
    except ValueError:  # an HTTP date: fall back to our own backoff
        return None
