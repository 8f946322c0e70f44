"""What perceptlab asks of Prolific: a draft study from a design, the review of its submissions
(who is approved, rejected or asked to return, and why), and bonuses.

Pure functions of the design, the stored sessions and Prolific's lists, so a dry run and a real
run decide the same; `perceptlab prolific ...` sends what they decide with `prolific.Prolific`.
"""

from __future__ import annotations

import csv
import io
import math
import statistics
from dataclasses import dataclass
from decimal import Decimal, InvalidOperation
from pathlib import Path
from typing import Literal

from perceptlab.server.design.loading import LoadedDesign
from perceptlab.server.design.schedule import between_cells, clip_files, schedule
from perceptlab.server.design.schema import Design
from perceptlab.server.panels.prolific import AWAITING_REVIEW, DEVICES, URL_PARAMETERS
from perceptlab.server.participation.adaptive import clip_orders, method_of
from perceptlab.server.store.models import Experiment, ExperimentVersion, Participant
from sqlalchemy import select
from sqlalchemy.orm import Session

RESPONSE_SECONDS = 4.0  # per trial, after the clip: read the question, press a key
OVERHEAD_MINUTES = 2.0  # consent, instructions, the end page (and calibration, when declared)


@dataclass(frozen=True)
class Estimate:
    minutes: int
    how: str  # one line saying where the number comes from


def estimate_minutes(
    loaded: LoadedDesign,
    *,
    response_seconds: float = RESPONSE_SECONDS,
    overhead_minutes: float = OVERHEAD_MINUTES,
) -> Estimate:
    """Minutes a session takes: overhead + sum over trials of (clip duration + response time).

    The trials are the longest schedule of any between cell (practice and catch trials
    included), and every adaptive procedure's most trials (`stop.trials`), each playing the
    clips of the procedure's start; each clip plays once. A clip's duration is frames / fps
    from the clip folder's `manifest.csv` (written by `perceptlab stimuli build`), else read
    from the file itself.
    """
    design = loaded.design
    trials = max((schedule(design, 1, cell) for cell in between_cells(design)), key=len)
    files = {stimulus.id: stimulus.file for stimulus in design.every_stimulus}
    played = [clip_files(trial, files) for trial in trials]  # a choice trial plays two
    played += _adaptive_plays(design)
    durations = clip_seconds(loaded.clip_dir, {file for clips in played for file in clips})
    clips = [sum(durations[file] for file in clips) for clips in played]
    seconds = overhead_minutes * 60 + sum(clips) + response_seconds * len(played)
    minutes = max(1, math.ceil(seconds / 60 - 1e-9))
    how = (
        f"{minutes} min = {overhead_minutes:g} min (consent, instructions, end) + {len(played)} "
        f"trials x (clip {statistics.mean(clips):.1f} s on average + {response_seconds:g} s "
        "to respond), rounded up"
    )
    return Estimate(minutes, how)


def _adaptive_plays(design: Design) -> list[list[str]]:
    """The clips of each adaptive trial a session may have, at most: each procedure's
    `stop.trials` trials, priced at the clips of its start value."""
    plays = []
    for procedure in design.adaptive.procedures if design.adaptive else []:
        start = [clip.file for clip in clip_orders(procedure, method_of(procedure).value, design)]
        plays += [start] * procedure.stop.trials
    return plays


def clip_seconds(clip_dir: Path, files: set[str]) -> dict[str, float]:
    """Each clip's duration in seconds: from the manifest, else from the video file."""
    known: dict[str, float] = {}
    manifest = clip_dir / "manifest.csv"
    if manifest.is_file():
        with manifest.open(newline="", encoding="utf-8") as handle:
            for row in csv.DictReader(handle):
                try:
                    known[row["file"]] = int(row["frames"]) / float(row["fps"])
                except (KeyError, TypeError, ValueError, ZeroDivisionError):
                    continue  # a row we cannot read: the file itself is measured below
    missing = sorted(
        file for file in files if file not in known and not (clip_dir / file).is_file()
    )
    if missing:
        raise ValueError(
            f"clip durations unknown: {', '.join(missing[:5])} not in {clip_dir} (build the "
            "clips with `perceptlab stimuli build`, or give --minutes)"
        )
    from imageio_ffmpeg import count_frames_and_secs

    for file in sorted(files - known.keys()):
        known[file] = count_frames_and_secs(str(clip_dir / file))[1]
    return {file: known[file] for file in files}


def study_url(base: str, slug: str) -> str:
    """The participant URL Prolific opens, its placeholders filled per participant by Prolific."""
    if not base.startswith(("https://", "http://")):
        raise ValueError("--url must start with https:// (the public address of the server)")
    return f"{base.rstrip('/')}/e/{slug}?{URL_PARAMETERS}"


def completion_codes(design: Design) -> list[dict]:
    """Prolific's completion_codes: the code the end page redirects with, to be reviewed by hand.

    Prolific checks a returned code against the codes given when the study is created, so a
    study needs its code in advance: a design without a fixed `completion_code` gives each
    participant a random code that Prolific cannot know.
    """
    if not design.completion_code:
        raise ValueError(
            f"design '{design.slug}' has no completion_code: Prolific needs the code in advance "
            "(add e.g. `completion_code: DONE2026` to the design)"
        )
    # Studies > Create a draft study: {code, code_type: COMPLETED, actions: [MANUALLY_REVIEW]};
    # manual review, because `perceptlab prolific review` approves only those the rules keep.
    action = {"action": "MANUALLY_REVIEW"}
    return [{"code": design.completion_code, "code_type": "COMPLETED", "actions": [action]}]


def draft_study(
    design: Design,
    *,
    url: str,
    reward_cents: int,
    minutes: int,
    devices: list[str] | None = None,
) -> dict:
    """The body of Studies > Create a draft study for a design."""
    if design.recruitment != "prolific":
        raise ValueError(
            f"design '{design.slug}' has recruitment '{design.recruitment}': set `recruitment: "
            "prolific` so the server keeps the Prolific ids and sends participants back with the "
            "completion code"
        )
    devices = devices or ["desktop"]  # clips are timed and sized for a desktop screen
    unknown = [device for device in devices if device not in DEVICES]
    if unknown:
        raise ValueError(f"--devices: {', '.join(unknown)} is not one of {', '.join(DEVICES)}")
    return {
        "name": design.title,
        "internal_name": design.slug,
        "description": design.description or design.title,
        "external_study_url": study_url(url, design.slug),
        "prolific_id_option": "url_parameters",
        "completion_codes": completion_codes(design),
        "total_available_places": design.target_participants,
        "estimated_completion_time": minutes,
        "reward": reward_cents,
        "device_compatibility": devices,
        "filters": [],
    }


@dataclass(frozen=True)
class PanelRecord:
    """One stored session as Prolific knows it."""

    number: int  # the participant number of the export and the exclusions
    prolific_pid: str | None
    study_id: str | None
    session_id: str | None
    completed: bool
    completion_code: str | None


def panel_records(session: Session, slug: str) -> list[PanelRecord]:
    """Every session of the experiment with its Prolific ids (the one place that reads them)."""
    query = (
        select(
            Participant.id, Participant.panel, Participant.completed_at, Participant.completion_code
        )
        .join(ExperimentVersion, Participant.version_id == ExperimentVersion.id)
        .join(Experiment, ExperimentVersion.experiment_id == Experiment.id)
        .where(Experiment.slug == slug, Participant.pilot.is_(False))  # a pilot is no submission
        .order_by(Participant.id)
    )
    return [
        PanelRecord(
            number=number,
            prolific_pid=(panel or {}).get("PROLIFIC_PID"),
            study_id=(panel or {}).get("STUDY_ID"),
            session_id=(panel or {}).get("SESSION_ID"),
            completed=completed_at is not None,
            completion_code=code,
        )
        for number, panel, completed_at, code in session.execute(query)
    ]


Action = Literal["approve", "reject", "return", "leave"]


@dataclass(frozen=True)
class Decision:
    submission: str
    participant: str  # the Prolific participant id
    action: Action
    reason: str
    number: int | None = None  # the stored session's participant number, if one was found
    category: str | None = None  # Prolific's rejection_category, for a rejection


# The exclusion rules' reasons (study.exclusions) as Prolific's rejection categories.
CATEGORIES = {
    "failed": "FAILED_CHECK",  # failed N catch trial(s)
    "median rt": "TOO_QUICKLY",
    "rated a clip that had not played": "FAILED_INSTRUCTIONS",
    "the same rating on every trial": "LOW_EFFORT",
}


def rejection_category(reason: str) -> str:
    first = reason.split("; ")[0]
    return next((cat for start, cat in CATEGORIES.items() if first.startswith(start)), "OTHER")


def rejection_message(reason: str) -> str:
    """What the participant reads; Prolific wants at least 100 characters."""
    return (
        f"Thank you for taking part. Your submission did not pass the study's data-quality "
        f"checks ({reason}), which are applied in the same way to every participant, so it "
        "cannot be approved. Please message us through Prolific if you think this is a mistake."
    )


def decide(
    submissions: list[dict],
    records: list[PanelRecord],
    excluded: list[dict],
    study_id: str,
    *,
    excluded_action: Literal["reject", "return"] = "reject",
    held: dict[int, str] | None = None,
) -> list[Decision]:
    """Approve completed sessions the exclusion rules keep; reject (or ask to return) the ones
    they leave out; ask those without a completed session to return; leave the rest alone,
    and so the sessions `held` back from their code (participant -> why; the design's
    `quality:`), for the experimenter to include or exclude first.

    Only submissions AWAITING REVIEW are decided: active ones are still running, the others are
    already approved, rejected, returned or timed out.
    """
    reasons = {entry["participant"]: entry["reason"] for entry in excluded}
    decisions = []
    for submission in submissions:
        sid, pid = submission["id"], submission.get("participant_id") or ""
        status = submission.get("status", "")
        record = _match(records, submission, study_id)
        number = record.number if record else None
        if status != AWAITING_REVIEW:
            decisions.append(Decision(sid, pid, "leave", f"{status} on Prolific", number))
        elif submission.get("return_requested"):
            decisions.append(Decision(sid, pid, "leave", "a return was already requested", number))
        elif record is None:
            reason = "no session with this Prolific ID reached the experiment"
            decisions.append(Decision(sid, pid, "return", reason))
        elif not record.completed:
            decisions.append(Decision(sid, pid, "return", "the session was not completed", number))
        elif number in reasons:
            reason = reasons[number]
            category = rejection_category(reason) if excluded_action == "reject" else None
            decisions.append(Decision(sid, pid, excluded_action, reason, number, category))
        elif held and number in held:
            reason = f"its code was held back ({held[number]}): include or exclude it first"
            decisions.append(Decision(sid, pid, "leave", reason, number))
        else:
            reason = "completed, kept by the exclusion rules"
            decisions.append(Decision(sid, pid, "approve", reason, number))
    return decisions


def _match(records: list[PanelRecord], submission: dict, study_id: str) -> PanelRecord | None:
    """The stored session of a submission: by SESSION_ID (the submission id), else by
    PROLIFIC_PID within this study, preferring a completed session."""
    by_session = [r for r in records if r.session_id and r.session_id == submission["id"]]
    if by_session:
        return by_session[0]
    pid = submission.get("participant_id")
    same = [
        r for r in records if pid and r.prolific_pid == pid and r.study_id in (None, "", study_id)
    ]
    return next((r for r in same if r.completed), same[0] if same else None)


def flat_bonuses(submissions: list[dict], amount: Decimal) -> dict[str, Decimal]:
    """The same bonus for every participant whose submission is approved."""
    return {s["participant_id"]: amount for s in submissions if s.get("status") == "APPROVED"}


def unknown_bonus_ids(bonuses: dict[str, Decimal], submissions: list[dict]) -> list[str]:
    """Ids that took no part in the study (Prolific refuses the whole set for any of them)."""
    known = {s.get("participant_id") for s in submissions} | {s["id"] for s in submissions}
    return [participant for participant in bonuses if participant not in known]


def read_bonus_csv(text: str) -> dict[str, Decimal]:
    """`participant_id,amount` lines (a header line is allowed) as {participant: amount}."""
    bonuses: dict[str, Decimal] = {}
    for number, row in enumerate(csv.reader(io.StringIO(text)), start=1):
        if not row or not "".join(row).strip():
            continue
        if len(row) != 2:
            raise ValueError(f"bonus CSV line {number}: expected participant_id,amount")
        participant, amount_text = row[0].strip(), row[1].strip()
        if number == 1 and not _is_amount(amount_text):
            continue  # a header
        if participant in bonuses:
            raise ValueError(f"bonus CSV line {number}: {participant} appears twice")
        bonuses[participant] = bonus_amount(amount_text, f"bonus CSV line {number}")
    if not bonuses:
        raise ValueError("the bonus CSV has no participant_id,amount lines")
    return bonuses


def bonus_amount(text: str, where: str = "--amount") -> Decimal:
    """A bonus in the study's currency: positive, at most two decimals (Prolific's unit)."""
    try:
        amount = Decimal(text)
    except InvalidOperation:
        raise ValueError(f"{where}: '{text}' is not an amount such as 0.50") from None
    if not amount.is_finite() or amount <= 0 or amount != amount.quantize(Decimal("0.01")):
        raise ValueError(f"{where}: '{text}' must be positive with at most two decimals")
    return amount


def _is_amount(text: str) -> bool:
    try:
        return Decimal(text).is_finite()
    except InvalidOperation:
        return False


def cents(amount: str) -> int:
    """An amount in the account's currency ("2.50") as Prolific's `reward` wants it: cents."""
    return int(bonus_amount(amount, "--reward") * 100)


def per_hour(reward_cents: int, minutes: int) -> Decimal:
    """The reward per hour in the currency, which Prolific holds to a minimum."""
    return (Decimal(reward_cents) * 60 / minutes / 100).quantize(Decimal("0.01"))
