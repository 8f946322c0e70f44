"""schemathesis against the app's OpenAPI schema, in process (ASGI): no input gives a 5xx,
and every refusal is a JSON error.

Two thirds of the generated cases get a real participant's token and a served slug, and a third
an answer on the demo's scale, so the fuzzed bodies reach the checks behind authorisation (scale,
due trial, plays, completion) and not only the 404.
"""

from __future__ import annotations

import itertools
import random
import uuid
from collections import Counter

import pytest
import schemathesis
from fastapi.testclient import TestClient
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from perceptlab.server.config import Settings
from perceptlab.server.http.app import create_app
from schemathesis import GenerationMode

MAX_EXAMPLES = 60  # per operation: bounded, so the run stays within seconds per database


@pytest.fixture
def fuzz_app(database_url, experiments_dir):
    app = create_app(Settings(database_url=database_url, experiments_dir=experiments_dir))
    with TestClient(app) as client:  # runs startup; gives the real tokens the fuzzer borrows
        tokens = [
            client.post(
                "/api/e/demo/participants", json={"client_id": f"fuzz-{uuid.uuid4().hex}"}
            ).json()["token"]
            for _ in range(3)
        ]
        app.state.fuzz_tokens = tokens
        yield app


def on_scale(body: dict) -> None:
    """Bend a generated response towards an acceptable one: a demo trial, 1..7, one play."""
    if isinstance(body.get("trial_index"), int) and not isinstance(body["trial_index"], bool):
        body["trial_index"] %= 20
    if isinstance(body.get("value"), int | float) and not isinstance(body["value"], bool):
        body["value"] = 1 + int(abs(body["value"])) % 7
    if "plays" in body:
        body["plays"] = 1


def fuzz(operation, app) -> Counter:
    """Hypothesis over one operation's generated cases; the status codes seen, counted."""
    seen: Counter = Counter()
    turn, rng = itertools.count(), random.Random(operation.label)

    modes = [operation.as_strategy(mode) for mode in GenerationMode]  # valid and invalid input

    @given(case=st.one_of(modes))
    @settings(
        max_examples=MAX_EXAMPLES,
        deadline=None,
        suppress_health_check=list(HealthCheck),
        derandomize=True,
        database=None,
    )
    def run(case) -> None:
        variant = next(turn) % 3  # 0: as generated; 1: a real token; 2: and a real trial
        if variant and case.path_parameters:
            if "token" in case.path_parameters:
                case.path_parameters["token"] = rng.choice(app.state.fuzz_tokens)
            if "slug" in case.path_parameters:
                case.path_parameters["slug"] = "demo"
        body = case.body
        if variant == 2 and isinstance(body, dict):
            on_scale(body)
        response = case.call()
        seen[response.status_code] += 1
        assert response.status_code < 500, (
            f"{case.method} {case.formatted_path} -> {response.status_code}: "
            f"{response.text[:500]}\n{case.as_curl_command()}"
        )
        if response.status_code >= 400:  # refusals are JSON that say what is wrong
            assert response.json()["detail"], response.text

    run()
    return seen


@pytest.mark.slow
def test_no_input_makes_the_api_fail_with_a_5xx(fuzz_app):
    schema = schemathesis.openapi.from_asgi("/openapi.json", fuzz_app)
    operations = [result.ok() for result in schema.get_all_operations()]
    assert any("/responses" in operation.path for operation in operations)
    seen = {operation.label: fuzz(operation, fuzz_app) for operation in operations}
    print(seen)
    # The borrowed tokens got the fuzzed bodies past authorisation to the checks behind it.
    responses = next(counts for label, counts in seen.items() if label.endswith("/responses"))
    assert responses[422] > 0 and responses[404] > 0, responses
    assert responses[200] + responses[409] > 0, responses  # past the scale to the due check
