"""Whether a PROLIFIC_PID is really taking the study: checked with Prolific before a place is
held, when the server has a Prolific API token (`PERCEPTLAB_PROLIFIC_API_TOKEN`).

The study is the one the link names (`STUDY_ID`, which Prolific fills in): it must be a study
the token can read whose `external_study_url` is this experiment's page (`/e/SLUG`), so the id
of another study, or of someone else's, admits nobody. The PID must then have an ACTIVE
submission in it (Submissions > List submissions, filtered by study and status): Prolific makes
the submission when the participant opens the study, before they reach this server.

The active participants of each study are cached: a start found in the cache is admitted at
once (for `TTL_S`); any other start is checked against a listing *begun after it arrived*, so
someone who has just opened the study is found. One listing per study runs at a time, at most
one every `MIN_INTERVAL_S`: a flood of made-up ids costs Prolific one request a second, not one
each. The cache is per process (each worker keeps its own).

When Prolific cannot be reached, or refuses the token, no new session starts: the refusal is a
503 with Retry-After, which the page retries by itself (a session already started goes on).
Admitting unverified ids while Prolific is down would be the open door this closes.
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from urllib.parse import urlsplit

from perceptlab.server.config import Settings
from perceptlab.server.panels.prolific import DEFAULT_URL, Prolific, ProlificError
from perceptlab.server.refusal import Refusal

log = logging.getLogger("perceptlab")
TTL_S = 60.0  # how long a listing admits the ids it holds
MIN_INTERVAL_S = 1.0  # between two listings of one study
STUDY_TTL_S = 600.0  # how long a study's check (readable, this experiment's) holds
RETRY_AFTER_S = 30
TIMEOUT_S = 5.0  # a start waits no longer for one answer of Prolific's
MAX_STUDIES = 1000  # study checks remembered (made-up STUDY_IDs included) before starting over
UNREACHABLE = (
    "your place cannot be confirmed with Prolific just now: please try again in a minute "
    "(the page tries again by itself)"
)


@dataclass(frozen=True)
class _Listing:
    begun: float  # time.monotonic() when the request was sent
    active: frozenset[str]


class ProlificCheck:
    """Checks PIDs against one Prolific account; `admit(slug, study_id, pid)` or a Refusal."""

    def __init__(self, api: Callable[[], Prolific]) -> None:
        self._api = api
        self._lock = threading.Lock()
        self._study_locks: dict[str, threading.Lock] = {}
        self._listings: dict[str, _Listing] = {}
        self._studies: dict[tuple[str, str], tuple[float, bool]] = {}

    def admit(self, slug: str, study_id: str | None, pid: str) -> None:
        """Return if `pid` is taking Prolific study `study_id`, which must be experiment `slug`'s;
        otherwise refuse, saying why (503 and Retry-After when Prolific is out of reach)."""
        arrived = time.monotonic()
        if not study_id or not _plausible_id(study_id):
            raise Refusal(
                "invalid",
                "panel.STUDY_ID",
                "the link carries no valid STUDY_ID: please open the study from Prolific",
            )
        try:
            if not self._study_is(slug, study_id):
                raise Refusal(
                    "excluded",
                    "panel.STUDY_ID",
                    "this STUDY_ID is not a Prolific study of this experiment: please open the "
                    "study from Prolific",
                )
            if not self._active(study_id, pid, arrived):
                raise Refusal(
                    "excluded",
                    "panel.PROLIFIC_PID",
                    "Prolific has no session of this PROLIFIC_PID in this study: please open "
                    "the study from Prolific (and start it there first)",
                )
        except ProlificError as error:
            log.warning("cannot check a participant with Prolific: %s", error)
            raise Refusal(
                "unavailable", "panel.PROLIFIC_PID", UNREACHABLE, retry_after=RETRY_AFTER_S
            ) from None

    def _study_is(self, slug: str, study_id: str) -> bool:
        known = self._studies.get((slug, study_id))
        if known is not None and time.monotonic() - known[0] < STUDY_TTL_S:
            return known[1]
        try:
            with self._api() as api:
                url = str(api.study(study_id).get("external_study_url") or "")
            ours = urlsplit(url).path.rstrip("/").endswith(f"/e/{slug}")
        except ProlificError as error:
            if error.status != 404:
                raise
            ours = False  # not a study this token can see
        if len(self._studies) >= MAX_STUDIES:  # made-up STUDY_IDs must not fill the memory
            self._studies.clear()
        self._studies[(slug, study_id)] = (time.monotonic(), ours)
        return ours

    def _active(self, study_id: str, pid: str, arrived: float) -> bool:
        listing = self._listings.get(study_id)
        if listing is not None and pid in listing.active and arrived - listing.begun < TTL_S:
            return True
        with self._lock:
            study_lock = self._study_locks.setdefault(study_id, threading.Lock())
        with study_lock:  # one listing at a time; those waiting share the next one
            listing = self._listings.get(study_id)
            if listing is None or listing.begun < arrived:
                if listing is not None:
                    time.sleep(max(0.0, listing.begun + MIN_INTERVAL_S - time.monotonic()))
                begun = time.monotonic()
                with self._api() as api:
                    listing = _Listing(begun, frozenset(api.active_participants(study_id)))
                self._listings[study_id] = listing
        return pid in listing.active


def _plausible_id(value: str) -> bool:
    return len(value) <= 64 and all(char.isalnum() or char in "-_" for char in value)


_CHECKS: dict[tuple[str, str], ProlificCheck] = {}
_CHECKS_LOCK = threading.Lock()


def prolific_check(settings: Settings) -> ProlificCheck | None:
    """The check for the server's Prolific token (one per token and service), or None when no
    token is set: a Prolific design then admits any PROLIFIC_PID of the right format."""
    token = settings.prolific_api_token
    if not token:
        return None
    url = settings.prolific_api_url or DEFAULT_URL
    with _CHECKS_LOCK:
        if (token, url) not in _CHECKS:
            _CHECKS[(token, url)] = ProlificCheck(
                lambda: Prolific(token, url, timeout=TIMEOUT_S, retries=0)
            )
        return _CHECKS[(token, url)]
