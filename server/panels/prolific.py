"""A client of Prolific's public API: draft studies, publishing, submissions, reviews, bonuses.

Every endpoint, payload and answer here follows Prolific's API reference (docs.prolific.com,
"API Reference"); the page each comes from is named beside it. Authentication (API Reference >
Introduction, and every endpoint page): an `Authorization: Token <token>` header. Errors
(Documentation > API fundamentals > Error codes): 400 bad request, 401 no valid token, 404,
405, 422 validation, 429 too many requests; the body is `{"error": {"status", "title",
"detail", ...}}` (some endpoints answer a plain `{"detail": ...}`).

The token comes from `PROLIFIC_API_TOKEN`; `PROLIFIC_API_URL` points the client elsewhere (a
staging service, or the loopback service of the tests).
"""

from __future__ import annotations

import os
import time
from collections.abc import Mapping
from decimal import Decimal
from typing import Any
from urllib.parse import urlsplit

import httpx

DEFAULT_URL = "https://api.prolific.com"
TOKEN_ENV = "PROLIFIC_API_TOKEN"
URL_ENV = "PROLIFIC_API_URL"

# Studies > Create a draft study: "url_parameters" makes Prolific fill the {{%...%}} placeholders.
URL_PARAMETERS = (
    "PROLIFIC_PID={{%PROLIFIC_PID%}}&STUDY_ID={{%STUDY_ID%}}&SESSION_ID={{%SESSION_ID%}}"
)
DEVICES = ("desktop", "tablet", "mobile")  # Create a draft study: device_compatibility
# Submissions > List study submissions: SubmissionShortStatus. Only these can still be reviewed.
AWAITING_REVIEW = "AWAITING REVIEW"
ACTIVE = "ACTIVE"  # a participant taking the study now
# Submissions > Approve or reject a submission: rejection_category, required with REJECT (the
# values as Prolific's own command-line client, prolific-oss/cli, lists them).
REJECTION_CATEGORIES = (
    "TOO_QUICKLY",
    "TOO_SLOWLY",
    "FAILED_INSTRUCTIONS",
    "INCOMP_LONGITUDINAL",
    "FAILED_CHECK",
    "LOW_EFFORT",
    "MALINGERING",
    "NO_CODE",
    "BAD_CODE",
    "NO_DATA",
    "UNSUPP_DEVICE",
    "OTHER",
)
MIN_REJECTION_MESSAGE = 100  # same page: "It must be at least 100 chars long."
RETRIES = 3  # a 429 is answered before anything is done, so sending again is safe


class ProlificError(RuntimeError):
    """Prolific refused a request, or could not be reached; the message says which and why.
    `status` is Prolific's HTTP status (None when it could not be reached)."""

    def __init__(self, message: str, status: int | None = None) -> None:
        super().__init__(message)
        self.status = status


class Prolific:
    """Prolific's API over HTTP. Use as a context manager, or call `close()`.

    Examples
    --------
    >>> with Prolific.from_environment() as api:  # doctest: +SKIP
    ...     study = api.create_study(payload)
    ...     api.publish(study["id"])
    """

    def __init__(
        self,
        token: str,
        base_url: str = DEFAULT_URL,
        *,
        timeout: float = 30.0,
        retries: int = RETRIES,
    ) -> None:
        if not token.strip():
            raise ProlificError(f"{TOKEN_ENV} is empty")
        parts = urlsplit(base_url)
        if parts.scheme not in ("http", "https") or not parts.netloc:
            raise ProlificError(f"{URL_ENV}: '{base_url}' is not an http(s) URL")
        self.base_url = base_url.rstrip("/")
        self.retries = retries
        self._origin = (parts.scheme, parts.netloc)
        self._http = httpx.Client(
            base_url=self.base_url,
            headers={"Authorization": f"Token {token.strip()}", "Accept": "application/json"},
            timeout=timeout,
        )

    @classmethod
    def from_environment(cls, environ: Mapping[str, str] | None = None) -> Prolific:
        """The client for the token in PROLIFIC_API_TOKEN (PROLIFIC_API_URL: another service)."""
        environ = os.environ if environ is None else environ
        token = environ.get(TOKEN_ENV, "")
        if not token.strip():
            raise ProlificError(
                f"{TOKEN_ENV} is not set: create an API token in Prolific (Settings > API "
                f"tokens) and run `export {TOKEN_ENV}=...` before this command"
            )
        return cls(token, environ.get(URL_ENV) or DEFAULT_URL)

    def __enter__(self) -> Prolific:
        return self

    def __exit__(self, *_exc: object) -> None:
        self.close()

    def close(self) -> None:
        self._http.close()

    # Studies > Create a draft study: POST /api/v1/studies/ -> 201 the study (status UNPUBLISHED)
    def create_study(self, payload: dict[str, Any]) -> dict[str, Any]:
        return self._call("POST", "/api/v1/studies/", payload)

    # Studies > Transition a study's status: POST /api/v1/studies/{id}/transition/ with
    # {"action": "PUBLISH"} (the action as Prolific's own command-line client sends it)
    def publish(self, study_id: str) -> dict[str, Any]:
        return self._call(
            "POST", f"/api/v1/studies/{_id(study_id)}/transition/", {"action": "PUBLISH"}
        )

    # Studies > Retrieve a study: GET /api/v1/studies/{id}/
    def study(self, study_id: str) -> dict[str, Any]:
        return self._call("GET", f"/api/v1/studies/{_id(study_id)}/")

    # Studies > List study submissions: GET /api/v1/studies/{id}/submissions/ -> {"results":
    # [{id, participant_id, status, started_at, completed_at, study_code, return_requested}]}.
    # A long list comes in pages: `_links.next.href` and `meta.count`, the pagination of every
    # Prolific list (as Prolific's own command-line client reads it); every page is read.
    def submissions(self, study_id: str) -> list[dict[str, Any]]:
        return self._every_page(f"/api/v1/studies/{_id(study_id)}/submissions/")

    # Submissions > List submissions: GET /api/v1/submissions/?study={id}&status=ACTIVE, the
    # submissions of a study in progress ("Filter by submission status ... ACTIVE"), in the same
    # pages; each has `participant_id`. Returns those participant ids.
    def active_participants(self, study_id: str) -> set[str]:
        url = f"/api/v1/submissions/?study={_id(study_id)}&status={ACTIVE}"
        return {str(item.get("participant_id")) for item in self._every_page(url)}

    def _every_page(self, first: str) -> list[dict[str, Any]]:
        results: list[dict[str, Any]] = []
        url: str | None = first
        seen = set()
        total = None
        while url is not None and url not in seen:
            seen.add(url)
            page = self._call("GET", url)
            results += page.get("results") or []
            total = (page.get("meta") or {}).get("count", total)
            url = self._next(page)
        if total is not None and total > len(results):
            raise ProlificError(
                f"Prolific listed {len(results)} of the study's {total} submissions and gave no "
                "link to the rest; nothing was decided"
            )
        return results

    # Submissions > Bulk approve submissions: POST /api/v1/submissions/bulk-approve/
    # {"submission_ids": [...]} (the variant the page recommends over study + participant ids)
    def approve(self, submission_ids: list[str]) -> None:
        if submission_ids:
            self._call(
                "POST", "/api/v1/submissions/bulk-approve/", {"submission_ids": submission_ids}
            )

    # Submissions > Approve or reject a submission: POST /api/v1/submissions/{id}/transition/
    # {"action": "REJECT", "message" (>= 100 characters), "rejection_category"}
    def reject(self, submission_id: str, message: str, category: str) -> dict[str, Any]:
        if category not in REJECTION_CATEGORIES:
            raise ProlificError(f"rejection category '{category}' is not one of Prolific's")
        if len(message) < MIN_REJECTION_MESSAGE:
            raise ProlificError(f"a rejection message needs {MIN_REJECTION_MESSAGE} characters")
        body = {"action": "REJECT", "message": message, "rejection_category": category}
        return self._call("POST", f"/api/v1/submissions/{_id(submission_id)}/transition/", body)

    # Submissions > Request the participant ... to return their response:
    # POST /api/v1/submissions/{id}/request-return/ {"request_return_reasons": [...]}
    def request_return(self, submission_id: str, reasons: list[str]) -> dict[str, Any]:
        body = {"request_return_reasons": reasons}
        return self._call("POST", f"/api/v1/submissions/{_id(submission_id)}/request-return/", body)

    # Bonuses > Set up bonuses: POST /api/v1/submissions/bonus-payments/ {"study_id",
    # "csv_bonuses": "<participant_id>,<amount>\n..."} -> 201 {"id", "amount", "fees", "vat",
    # "total_amount"}; amounts in the study's currency (1.50 is 1.50), totals in cents. Nothing
    # is paid yet.
    def set_up_bonuses(self, study_id: str, bonuses: dict[str, Decimal]) -> dict[str, Any]:
        rows = "\n".join(f"{participant},{amount:.2f}" for participant, amount in bonuses.items())
        body = {"study_id": study_id, "csv_bonuses": rows}
        return self._call("POST", "/api/v1/submissions/bonus-payments/", body)

    # Bonuses > Pay bonuses: POST /api/v1/bulk-bonus-payments/{id}/pay/. Not idempotent: every
    # call pays again, so it is sent once and never retried after an answer other than 429.
    def pay_bonuses(self, bulk_payment_id: str) -> None:
        self._call("POST", f"/api/v1/bulk-bonus-payments/{_id(bulk_payment_id)}/pay/", {})

    def _next(self, page: dict[str, Any]) -> str | None:
        href = (((page.get("_links") or {}).get("next")) or {}).get("href")
        if not href:
            return None
        parts = urlsplit(href)
        if parts.netloc and (parts.scheme, parts.netloc) != self._origin:
            # the token goes to the service it was made for, never to a host a page names
            raise ProlificError(f"Prolific's next page is on another host: {href}")
        return href

    def _call(self, method: str, url: str, body: dict | None = None) -> Any:
        for attempt in range(self.retries + 1):
            try:
                response = self._http.request(method, url, json=body)
            except httpx.HTTPError as error:
                raise ProlificError(f"cannot reach Prolific at {self.base_url}: {error}") from None
            if response.status_code == 429 and attempt < self.retries:
                time.sleep(_retry_after(response))
                continue
            _check(response, method, urlsplit(url).path or url)
            if not response.content:
                return {}
            try:
                return response.json()
            except ValueError:
                return response.text
        raise AssertionError("unreachable")  # the last attempt always returns or raises


def _id(value: str) -> str:
    """An id as a path segment: Prolific's ids are letters and digits (and dashes)."""
    if not value or not all(char.isalnum() or char in "-_" for char in value):
        raise ProlificError(f"'{value}' is not a Prolific id")
    return value


def _retry_after(response: httpx.Response) -> float:
    try:
        return min(max(float(response.headers.get("retry-after", "2")), 0.0), 30.0)
    except ValueError:
        return 2.0


def _check(response: httpx.Response, method: str, path: str) -> None:
    if response.is_success:
        return
    try:
        said = _describe(response.json())
    except ValueError:
        said = response.text.strip()[:300]
    said = f": {said}" if said else ""
    if response.status_code == 401:
        raise ProlificError(
            f"Prolific refused the token (401){said.rstrip('.')}. Check {TOKEN_ENV}: a token "
            "can be deleted, or belong to another workspace",
            401,
        )
    raise ProlificError(
        f"Prolific answered {response.status_code} to {method} {path}{said}", response.status_code
    )


def _describe(body: Any) -> str:
    """The human part of an error body: {"error": {"title", "detail"}}, {"detail"}, ..."""
    if isinstance(body, dict) and isinstance(body.get("error"), dict):
        error = body["error"]
        parts = [error.get("title"), _flatten(error.get("detail"))]
        parts.append(error.get("additional_information"))
        return " - ".join(str(part) for part in parts if part)
    if isinstance(body, dict):
        return _flatten(body.get("detail") or body.get("message") or body)
    return _flatten(body)


def _flatten(detail: Any) -> str:
    if isinstance(detail, dict):
        return "; ".join(f"{key}: {_flatten(value)}" for key, value in detail.items())
    if isinstance(detail, list):
        return ", ".join(_flatten(item) for item in detail)
    return "" if detail is None else str(detail)
