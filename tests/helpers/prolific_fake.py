"""A loopback stand-in for Prolific's API, for the tests of `perceptlab prolific`.

It implements the endpoints perceptlab uses as Prolific's API reference describes them (each
handler names its page), keeps their state (studies, submissions, transitions, bonuses), checks
every payload as those pages say and answers a wrong one with the documented error shape,
`{"error": {"status", "error_code", "title", "detail"}}`. It is stricter than the service in one
way: an unknown field in a draft study is an error, so that a misspelt field fails a test
instead of being ignored. Where the pages leave a detail open (the fee on a bonus, what bulk
approval does with a submission no longer awaiting review) it does the plausible thing and says
so. It listens on 127.0.0.1 only.
"""

from __future__ import annotations

import json
import secrets
import threading
import time
from dataclasses import dataclass, field
from datetime import UTC, datetime
from decimal import ROUND_CEILING, Decimal, InvalidOperation

import uvicorn
from fastapi import FastAPI, Request
from fastapi.responses import JSONResponse

from helpers.servers import free_port

TOKEN = "test-token-" + "x" * 20
# Studies > Create a draft study: the fields perceptlab may send, and their rules.
STUDY_FIELDS = {
    "name",
    "internal_name",
    "description",
    "external_study_url",
    "prolific_id_option",
    "completion_codes",
    "total_available_places",
    "estimated_completion_time",
    "maximum_allowed_time",
    "reward",
    "device_compatibility",
    "peripheral_requirements",
    "filters",
    "submissions_config",
}
REQUIRED = {
    "name",
    "description",
    "external_study_url",
    "prolific_id_option",
    "completion_codes",
    "total_available_places",
    "estimated_completion_time",
    "reward",
}
ID_OPTIONS = {"question", "url_parameters", "not_required"}
CODE_TYPES = {
    "COMPLETED",
    "FAILED_ATTENTION_CHECK",
    "FOLLOW_UP_STUDY",
    "GIVE_BONUS",
    "INCOMPATIBLE_DEVICE",
    "NO_CONSENT",
    "OTHER",
    "FIXED_SCREENOUT",
}
CODE_ACTIONS = {"MANUALLY_REVIEW", "AUTOMATICALLY_APPROVE", "AUTOMATICALLY_REJECT"}
DEVICES = {"desktop", "tablet", "mobile"}
STUDY_ACTIONS = {"PUBLISH", "PAUSE", "START", "STOP"}
REJECTION_CATEGORIES = {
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
}
# Submissions > The submission object: its statuses.
SUBMISSION_STATUSES = {
    "RESERVED",
    "ACTIVE",
    "TIMED-OUT",
    "AWAITING REVIEW",
    "APPROVED",
    "RETURNED",
    "REJECTED",
    "SCREENED OUT",
}
PLACEHOLDERS = ("{{%PROLIFIC_PID%}}", "{{%STUDY_ID%}}", "{{%SESSION_ID%}}")


class Refused(Exception):
    def __init__(self, status: int, detail: object, title: str = "Bad request") -> None:
        self.status, self.detail, self.title = status, detail, title


def new_id() -> str:
    return secrets.token_hex(12)  # Prolific's ids are 24 hexadecimal digits


def now() -> str:
    return datetime.now(UTC).isoformat().replace("+00:00", "Z")


@dataclass
class State:
    studies: dict[str, dict] = field(default_factory=dict)
    submissions: dict[str, dict] = field(default_factory=dict)
    bulk_bonuses: dict[str, dict] = field(default_factory=dict)
    payments: list[dict] = field(default_factory=list)  # one entry per pay call
    requests: list[tuple[str, str, object]] = field(default_factory=list)
    page_size: int = 20
    throttle: int = 0  # answer this many next requests with 429

    def add_submission(self, study_id: str, participant_id: str, **fields) -> dict:
        submission = {
            "id": fields.pop("id", None) or new_id(),
            "participant_id": participant_id,
            "status": "AWAITING REVIEW",
            "started_at": now(),
            "completed_at": now(),
            "has_siblings": False,
            "study_code": None,
            "return_requested": None,
            "study_id": study_id,
            **fields,
        }
        self.submissions[submission["id"]] = submission
        return submission

    def add_study(self, external_study_url: str, status: str = "ACTIVE") -> dict:
        """A published study of this account whose link is `external_study_url`."""
        study = {"id": new_id(), "external_study_url": external_study_url, "status": status}
        self.studies[study["id"]] = study
        return study

    def mutations(self) -> list[tuple[str, str, object]]:
        return [request for request in self.requests if request[0] != "GET"]


def create_app(state: State) -> FastAPI:
    app = FastAPI()

    @app.middleware("http")
    async def guard(request: Request, call_next):
        body = await request.body()
        payload = None
        if body:
            try:
                payload = json.loads(body)
            except ValueError:
                return _error(400, "the body is not JSON")
        state.requests.append((request.method, request.url.path, payload))
        if state.throttle > 0:
            state.throttle -= 1
            return _error(429, "Request was throttled.", "Too many requests", {"Retry-After": "0"})
        # Every page: `Authorization: Token <token>`; without it, 401.
        if request.headers.get("authorization") != f"Token {TOKEN}":
            return _error(401, "Invalid token.", "Unauthorized")
        request.state.payload = payload
        return await call_next(request)

    @app.exception_handler(Refused)
    async def refused_handler(_request: Request, refused: Refused):
        return _error(refused.status, refused.detail, refused.title)

    # Studies > Create a draft study
    @app.post("/api/v1/studies/", status_code=201)
    async def create_study(request: Request):
        body = _object(request)
        problems = _study_problems(body)
        if problems:
            raise Refused(400, problems)
        study = {**body, "id": new_id(), "status": "UNPUBLISHED", "places_taken": 0}
        state.studies[study["id"]] = study
        return study

    # Studies > Retrieve a study
    @app.get("/api/v1/studies/{study_id}/")
    async def get_study(study_id: str):
        return _study(state, study_id)

    # Studies > Transition a study's status: {"action": "PUBLISH"}, from a draft only
    @app.post("/api/v1/studies/{study_id}/transition/")
    async def transition_study(study_id: str, request: Request):
        study = _study(state, study_id)
        action = _object(request).get("action")
        if action not in STUDY_ACTIONS:
            raise Refused(400, {"action": [f"'{action}' is not a valid choice."]})
        if action == "PUBLISH":
            if study["status"] != "UNPUBLISHED":
                raise Refused(400, f"a study that is {study['status']} cannot be published")
            study["status"] = "ACTIVE"
        return study

    # Studies > List study submissions: pages of `limit` from `offset`, with `_links.next`
    @app.get("/api/v1/studies/{study_id}/submissions/")
    async def list_submissions(study_id: str, request: Request, limit: int = 0, offset: int = 0):
        _study(state, study_id)
        mine = [s for s in state.submissions.values() if s["study_id"] == study_id]
        limit = limit or state.page_size
        page = mine[offset : offset + limit]
        base = str(request.url.remove_query_params(["limit", "offset"]))
        following = f"{base}?limit={limit}&offset={offset + limit}"
        links = {
            "self": {"href": str(request.url), "title": "Current"},
            "next": {"href": following if offset + limit < len(mine) else None, "title": "Next"},
            "previous": {"href": None, "title": "Previous"},
            "last": {"href": f"{base}?limit={limit}&offset={len(mine)}", "title": "Last"},
        }
        short = [{k: v for k, v in s.items() if k != "study_id"} for s in page]
        return {"results": short, "_links": links, "meta": {"count": len(mine)}}

    # Submissions > List submissions: filtered by `study` and `status` (case-insensitive,
    # "underscore normalization": AWAITING_REVIEW is "AWAITING REVIEW"), in pages of `page_size`
    # (default 20) numbered from 1 by `page`, with `_links.next` and `meta.count` as every list.
    @app.get("/api/v1/submissions/")
    async def list_all_submissions(
        request: Request, study: str = "", status: str = "", page: int = 1, page_size: int = 0
    ):
        wanted = status.upper().replace("_", " ")
        if wanted and wanted not in SUBMISSION_STATUSES:
            raise Refused(400, {"status": [f"'{status}' is not a valid choice."]})
        mine = [
            s
            for s in state.submissions.values()
            if (not study or s["study_id"] == study) and (not wanted or s["status"] == wanted)
        ]
        size = page_size or state.page_size
        chunk = mine[(page - 1) * size : page * size]
        following = None
        if page * size < len(mine):
            following = str(request.url.include_query_params(page=page + 1, page_size=size))
        links = {"self": {"href": str(request.url)}, "next": {"href": following}}
        return {"results": chunk, "_links": links, "meta": {"count": len(mine)}}

    # Submissions > Approve or reject a submission: idempotent; REJECT needs a message of 100
    # characters or more and a rejection_category.
    @app.post("/api/v1/submissions/{submission_id}/transition/")
    async def transition_submission(submission_id: str, request: Request):
        submission = _submission(state, submission_id)
        body = _object(request)
        action = body.get("action")
        target = {"APPROVE": "APPROVED", "REJECT": "REJECTED"}.get(action)
        if target is None:
            raise Refused(400, {"action": [f"'{action}' is not handled here"]})
        if action == "REJECT":
            problems = {}
            if len(body.get("message") or "") < 100:
                problems["message"] = ["Ensure this field has at least 100 characters."]
            if body.get("rejection_category") not in REJECTION_CATEGORIES:
                problems["rejection_category"] = ["A valid rejection category is required."]
            if problems:
                raise Refused(400, problems)
        if submission["status"] == target:
            return _detail(submission)  # the same request twice: the second is ignored
        if submission["status"] != "AWAITING REVIEW":
            raise Refused(400, f"a submission that is {submission['status']} cannot be changed")
        submission["status"] = target
        submission["review"] = {k: v for k, v in body.items() if k != "action"}
        return _detail(submission)

    # Submissions > Bulk approve submissions: submission ids, or a study id and participant ids
    @app.post("/api/v1/submissions/bulk-approve/")
    async def bulk_approve(request: Request):
        body = _object(request)
        if "submission_ids" in body:
            ids = body["submission_ids"]
            chosen = [state.submissions.get(i) for i in ids] if isinstance(ids, list) else None
        elif "study_id" in body and "participant_ids" in body:
            pids = set(body["participant_ids"])
            chosen = [
                s
                for s in state.submissions.values()
                if s["study_id"] == body["study_id"] and s["participant_id"] in pids
            ]
        else:
            raise Refused(400, "give submission_ids, or study_id and participant_ids")
        if not chosen or any(s is None for s in chosen):
            raise Refused(400, {"submission_ids": ["unknown submission ids"]})
        waiting = [s["id"] for s in chosen if s["status"] != "AWAITING REVIEW"]
        if waiting:
            raise Refused(400, {"submission_ids": [f"not awaiting review: {', '.join(waiting)}"]})
        for submission in chosen:
            submission["status"] = "APPROVED"
        return {"message": "The request to bulk approve is being processed."}

    # Submissions > Request the participant ... to return: {"request_return_reasons": [...]}
    @app.post("/api/v1/submissions/{submission_id}/request-return/")
    async def request_return(submission_id: str, request: Request):
        submission = _submission(state, submission_id)
        reasons = _object(request).get("request_return_reasons")
        if (
            not isinstance(reasons, list)
            or not reasons
            or not all(isinstance(r, str) and r.strip() for r in reasons)
        ):
            raise Refused(400, {"request_return_reasons": ["a list of reasons is required"]})
        submission["return_requested"] = now()
        submission["return_reasons"] = reasons
        return {key: submission[key] for key in ("id", "status", "return_requested")} | {
            "participant": submission["participant_id"]
        }

    # Bonuses > Set up bonuses: "<participant_id|submission_id>,<amount>" lines of the study
    @app.post("/api/v1/submissions/bonus-payments/", status_code=201)
    async def set_up_bonuses(request: Request):
        body = _object(request)
        study = _study(state, str(body.get("study_id")))
        rows, bad = [], []
        for line in str(body.get("csv_bonuses") or "").splitlines():
            who, _, amount = line.partition(",")
            try:
                value = Decimal(amount)
            except InvalidOperation:
                value = Decimal(0)
            if not _in_study(state, who, study["id"]) or value <= 0:
                bad.append(who or line)
            else:
                rows.append((who, value))
        if bad or not rows:
            raise Refused(400, {"csv_bonuses": [f"invalid ids or amounts: {', '.join(bad)}"]})
        amount = sum(value for _, value in rows) * 100  # answered in cents
        fees = (amount / 3).quantize(Decimal("0.01"), ROUND_CEILING)  # the page's 850 -> 283.34
        bulk = {
            "id": new_id(),
            "study": study["id"],
            "amount": float(amount),
            "fees": float(fees),
            "vat": 0.0,
            "total_amount": float(amount + fees),
        }
        state.bulk_bonuses[bulk["id"]] = {**bulk, "rows": rows}
        return bulk

    # Bonuses > Pay bonuses: asynchronous, and NOT idempotent (each call pays again)
    @app.post("/api/v1/bulk-bonus-payments/{bulk_id}/pay/", status_code=202)
    async def pay(bulk_id: str):
        bulk = state.bulk_bonuses.get(bulk_id)
        if bulk is None:
            raise Refused(404, "Not found.", "Not found")
        state.payments.append({"bulk": bulk_id, "rows": list(bulk["rows"])})
        return f"Bulk bonus payment with ID {bulk_id} is being processed asynchronously."

    return app


def _error(status: int, detail: object, title: str = "Bad request", headers=None) -> JSONResponse:
    body = {"error": {"status": status, "error_code": status * 1000, "title": title}}
    body["error"]["detail"] = detail
    return JSONResponse(body, status_code=status, headers=headers)


def _object(request: Request) -> dict:
    payload = request.state.payload
    if not isinstance(payload, dict):
        raise Refused(400, "the body must be a JSON object")
    return payload


def _study(state: State, study_id: str) -> dict:
    if study_id not in state.studies:
        raise Refused(404, "Not found.", "Not found")
    return state.studies[study_id]


def _submission(state: State, submission_id: str) -> dict:
    if submission_id not in state.submissions:
        raise Refused(404, "Not found.", "Not found")
    return state.submissions[submission_id]


def _in_study(state: State, who: str, study_id: str) -> bool:
    return any(
        s["study_id"] == study_id and who in (s["id"], s["participant_id"])
        for s in state.submissions.values()
    )


def _detail(submission: dict) -> dict:
    keys = ("id", "started_at", "status", "study_id", "completed_at")
    return {key: submission[key] for key in keys} | {
        "entered_code": submission["study_code"],
        "participant": submission["participant_id"],
    }


def _study_problems(body: dict) -> dict[str, list[str]]:
    problems: dict[str, list[str]] = {}

    def say(name: str, message: str) -> None:
        problems.setdefault(name, []).append(message)

    for name in sorted(set(body) - STUDY_FIELDS):
        say(name, "Unknown field.")
    for name in sorted(REQUIRED - set(body)):
        say(name, "This field is required.")
    if not isinstance(body.get("name", ""), str) or not body.get("name", "x"):
        say("name", "This field may not be blank.")
    url = body.get("external_study_url", "")
    if not isinstance(url, str) or not url.startswith(("https://", "http://")):
        say("external_study_url", "Enter a valid URL.")
    option = body.get("prolific_id_option", "url_parameters")
    if option not in ID_OPTIONS:
        say("prolific_id_option", f"'{option}' is not a valid choice.")
    if option == "url_parameters" and isinstance(url, str) and PLACEHOLDERS[0] not in url:
        say("external_study_url", "url_parameters needs {{%PROLIFIC_PID%}} in the URL.")
    codes = body.get("completion_codes", [])
    if not isinstance(codes, list) or (not codes and "completion_codes" in body):
        say("completion_codes", "Specify at least one completion code.")
        codes = []
    for code in codes:
        if not isinstance(code, dict) or not code.get("code"):
            say("completion_codes", "Each code needs a code.")
            continue
        if code.get("code_type") not in CODE_TYPES:
            say("completion_codes", f"'{code.get('code_type')}' is not a valid code_type.")
        actions = code.get("actions")
        if not isinstance(actions, list) or any(
            not isinstance(a, dict) or a.get("action") not in CODE_ACTIONS for a in actions
        ):
            say("completion_codes", "actions must be a list of valid actions.")
    texts = [c.get("code") for c in codes if isinstance(c, dict)]
    if len(texts) != len(set(texts)):
        say("completion_codes", "Each code must be unique within a study.")
    for name in ("total_available_places", "estimated_completion_time", "reward"):
        value = body.get(name, 1)
        if not isinstance(value, int) or isinstance(value, bool) or value < 1:
            say(name, "A positive integer is required.")
    devices = body.get("device_compatibility", ["desktop"])
    if not isinstance(devices, list) or not devices or not set(devices) <= DEVICES:
        say("device_compatibility", f"choose from {sorted(DEVICES)}.")
    return problems


class FakeProlific:
    """The fake on a free loopback port, in a thread: `url`, `state`, `reset()`, `stop()`."""

    def __init__(self) -> None:
        self.state = State()
        self.port = free_port()
        self.url = f"http://127.0.0.1:{self.port}"
        config = uvicorn.Config(
            create_app(self.state), host="127.0.0.1", port=self.port, log_level="warning"
        )
        self.server = uvicorn.Server(config)
        self.thread = threading.Thread(target=self.server.run, daemon=True)

    def start(self) -> FakeProlific:
        self.thread.start()
        deadline = time.monotonic() + 10
        while not self.server.started:
            if time.monotonic() > deadline:
                raise RuntimeError("the fake Prolific did not start within 10 s")
            time.sleep(0.02)
        return self

    def reset(self) -> None:
        self.state.__init__()

    def stop(self) -> None:
        self.server.should_exit = True
        self.thread.join(timeout=10)
