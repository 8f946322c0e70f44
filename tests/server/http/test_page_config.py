"""The page config (`PageConfig`) on SQLite and PostgreSQL: the page embeds the served version's,
the API serves it and the participant's own version's, and the OpenAPI schema documents both."""

from __future__ import annotations

import json
import re
import uuid

import pytest
from fastapi.testclient import TestClient
from helpers.paths import TESTS
from perceptlab.server.config import Settings
from perceptlab.server.design.loading import load_design
from perceptlab.server.http.app import create_app
from perceptlab.server.http.page_config import PageConfig, page_config

EMBEDDED = re.compile(r'<script type="application/json" id="config">(.*?)</script>', re.S)

DESIGN = """\
slug: config-test
title: Config test, five points
consent: First **consent**.
instructions: Rate each clip.
scale: {type: likert, points: 5, anchors: {1: low, 5: high}}
factors:
  - {name: profile, levels: [model, linear, ease]}
stimuli:
  - {id: s-model, file: s-model.mp4, levels: {profile: model}}
  - {id: s-linear, file: s-linear.mp4, levels: {profile: linear}}
  - {id: s-ease, file: s-ease.mp4, levels: {profile: ease}}
clips: {dir: CLIPS}
"""


@pytest.mark.slow
def test_the_page_embeds_the_config_that_the_api_serves(client):
    page = client.get("/e/demo").text
    embedded = json.loads(EMBEDDED.search(page).group(1))
    served = client.get("/api/e/demo/config").json()
    texts = served.pop("texts")
    assert embedded == served  # the texts are in the page itself, not twice
    assert served["version"] == 1 and served["scale"]["points"] == 7
    assert served["practice_trials"] == 2 and served["preview"] is None
    assert texts["consent_html"] in page and texts["end_html"] in page
    assert "<strong>demo study</strong>" in texts["consent_html"]
    assert "<kbd>1</kbd>–<kbd>7</kbd>" in texts["keys_html"]
    assert client.get("/api/e/nope/config").status_code == 404


def test_an_mturk_design_names_its_preview_value(client):
    config = client.get("/api/e/mturk-test/config").json()
    assert config["preview"] == {"param": "assignmentId", "value": "ASSIGNMENT_ID_NOT_AVAILABLE"}
    assert config["id_param"] == "workerId"


@pytest.mark.slow
def test_a_prolific_design_gives_the_page_its_no_consent_url(client):
    # The page sends someone who declines to this URL; it is made on the server only
    # (server/panels/protocols.py), never rebuilt by the page.
    config = client.get("/api/e/people-panel/config").json()
    assert config["no_consent_code"] == "NOCONSENT"
    assert config["no_consent_url"] == "https://app.prolific.com/submissions/complete?cc=NOCONSENT"
    assert client.get("/api/e/demo/config").json()["no_consent_url"] is None


@pytest.fixture
def edited(database_url, experiments_dir, tmp_path):
    """An app serving a 5-point design, and a function that edits it to 7 points and reloads
    it (as a restart does): the registry then serves version 2."""
    folder = tmp_path / "experiments"
    folder.mkdir()
    path = folder / "config-test.yaml"
    path.write_text(DESIGN.replace("CLIPS", str(experiments_dir / "clips" / "prolific-test")))
    app = create_app(Settings(database_url=database_url, experiments_dir=folder))

    def edit() -> None:
        text = path.read_text().replace("five points", "seven points")
        path.write_text(text.replace("points: 5", "points: 7").replace("First", "Second"))
        app.state.registry.add(load_design(path))

    with TestClient(app) as client:
        client.edit = edit
        yield client


def test_a_participant_gets_the_config_of_their_own_version_after_an_edit(edited):
    client = edited
    state = client.post(
        "/api/e/config-test/participants", json={"client_id": uuid.uuid4().hex}
    ).json()
    client.edit()
    served = client.get("/api/e/config-test/config").json()
    assert (served["version"], served["scale"]["points"]) == (2, 7)
    assert "seven points" in client.get("/e/config-test").text

    token = state["token"]
    own = client.get(f"/api/participants/{token}/config").json()
    assert client.get(f"/api/participants/{token}").json()["version"] == own["version"] == 1
    assert own["scale"]["points"] == 5 and own["texts"]["title"] == "Config test, five points"
    assert "First <strong>consent</strong>" in own["texts"]["consent_html"]
    answer = {"trial_index": 0, "rt_ms": 500, "plays": 1, "idempotency_key": uuid.uuid4().hex}
    refused = client.post(f"/api/participants/{token}/responses", json={**answer, "value": 7})
    assert refused.status_code == 422  # checked against the session's version, as the page is
    stored = client.post(f"/api/participants/{token}/responses", json={**answer, "value": 5})
    assert stored.status_code == 200, stored.text

    newcomer = client.post(
        "/api/e/config-test/participants", json={"client_id": uuid.uuid4().hex}
    ).json()
    assert newcomer["version"] == 2
    assert client.get(f"/api/participants/{newcomer['token']}/config").json() == served
    assert client.get("/api/participants/" + "x" * 30 + "/config").status_code == 404


def test_the_openapi_schema_documents_both_config_routes(client):
    schema = client.get("/openapi.json").json()
    for path in ("/api/e/{slug}/config", "/api/participants/{token}/config"):
        ok = schema["paths"][path]["get"]["responses"]["200"]["content"]["application/json"]
        assert ok["schema"] == {"$ref": "#/components/schemas/PageConfig"}
    documented = schema["components"]["schemas"]["PageConfig"]
    assert set(documented["required"]) == set(PageConfig.model_fields)
    assert documented["properties"]["scale"]["discriminator"]["propertyName"] == "type"


def test_a_choice_design_says_how_to_play_both_clips_and_answer():
    """The keys line of a choice design: the start key plays both clips, then 1 or F chooses the
    first and 2 or J the second; its practice trials are its practice pairs (here one pair of
    two practice stimuli)."""
    path = TESTS / "designs" / "choice-test.yaml"
    config = page_config(load_design(path, check_files=False).design, 1)
    assert config.trial == "choice" and config.practice_trials == 1
    assert config.texts.keys_html == (
        "You start with 1 practice trials. On each trial press <kbd>Space</kbd> to play both "
        "clips; then press <kbd>1</kbd> or <kbd>F</kbd> for the first, <kbd>2</kbd> or "
        "<kbd>J</kbd> for the second."
    )
