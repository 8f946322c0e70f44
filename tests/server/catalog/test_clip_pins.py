"""A session's clips are part of its version: moving ``clips.dir`` to a folder with other files
of the same names serves started sessions the same bytes at the same URLs and newcomers the new
ones, and so does deleting or rebuilding a clip; once a version's clips are gone from every
folder (the folder deleted) its URLs are not served (never other bytes), a served version whose
clips are gone takes no newcomers, and the dashboard says why."""

from __future__ import annotations

import shutil
import uuid
from pathlib import Path

import pytest
from helpers.taking_part import app_client
from perceptlab.server.config import Settings
from perceptlab.server.http.app import create_app
from starlette.testclient import TestClient

TOKEN = "t0ken-for-the-clip-pin-tests"
FILES = ["model-9-1.mp4", "linear-9-1.mp4", "ease-9-1.mp4"]
DESIGN = """\
slug: pinned
title: Pinned
consent: Test consent.
instructions: Rate each clip.
scale: {{type: likert, points: 7}}
factors:
  - {{name: profile, levels: [model, linear, ease]}}
stimuli:
  - {{id: p-model, file: model-9-1.mp4, levels: {{profile: model}}}}
  - {{id: p-linear, file: linear-9-1.mp4, levels: {{profile: linear}}}}
  - {{id: p-ease, file: ease-9-1.mp4, levels: {{profile: ease}}}}
clips: {{dir: {folder}}}
"""


def site(tmp_path: Path, experiments_dir: Path) -> Path:
    """Designs in experiments/, clip folders beside it: clips-a holds the demo's 9-frame clips;
    clips-b the 13-frame ones under the same names (other bytes of the same files)."""
    demo = experiments_dir.parent / "stimuli" / "clips" / "demo"
    for folder, frames in (("clips-a", "9"), ("clips-b", "13")):
        (tmp_path / folder).mkdir()
        for file in FILES:
            shutil.copy(demo / file.replace("-9-", f"-{frames}-"), tmp_path / folder / file)
    designs = tmp_path / "experiments"
    designs.mkdir()
    (designs / "pinned.yaml").write_text(DESIGN.format(folder="../clips-a"))
    return designs


def until(check, seconds: float = 20.0):
    """Poll `check` until it returns something true (the watcher works in the background)."""
    import time

    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        if found := check():
            return found
        time.sleep(0.1)
    raise AssertionError(f"not within {seconds} s")


def start(client) -> dict:
    reply = client.post("/api/e/pinned/participants", json={"client_id": uuid.uuid4().hex})
    assert reply.status_code == 200, reply.text
    return reply.json()


def served_bytes(client, state: dict) -> dict[str, bytes]:
    """Each trial's clip URL → the bytes served there."""
    out = {}
    for trial in state["trials"]:
        reply = client.get(trial["clip_url"])
        assert reply.status_code == 200, trial["clip_url"]
        out[trial["clip_url"]] = reply.content
    return out


def folder_bytes(folder: Path) -> set[bytes]:
    return {(folder / file).read_bytes() for file in FILES}


def version(client) -> int:
    return client.get("/api/e/pinned/config").json()["version"]


@pytest.mark.slow
def test_moving_the_clip_folder_mid_study_serves_started_sessions_the_same_bytes(
    database_url, tmp_path, experiments_dir
):
    designs = site(tmp_path, experiments_dir)
    with app_client(database_url, designs, admin_token=TOKEN) as client:
        first = start(client)
        assert first["version"] == 1
        before = served_bytes(client, first)
        assert set(before.values()) == folder_bytes(tmp_path / "clips-a")

        (designs / "pinned.yaml").write_text(DESIGN.format(folder="../clips-b"))
        until(lambda: version(client) == 2)
        resumed = client.get(f"/api/participants/{first['token']}").json()
        assert resumed["version"] == 1
        assert [t["clip_url"] for t in resumed["trials"]] == [
            t["clip_url"] for t in first["trials"]
        ]
        assert served_bytes(client, resumed) == before  # byte for byte, at the same URLs
        newcomer = start(client)
        assert newcomer["version"] == 2
        assert set(served_bytes(client, newcomer).values()) == folder_bytes(tmp_path / "clips-b")

        # In the old folder a clip deleted and another rebuilt with other bytes: the started
        # session is still served the bytes it started with (the folder kept a copy of each).
        (tmp_path / "clips-a" / FILES[0]).unlink()
        shutil.copy(tmp_path / "clips-b" / FILES[1], tmp_path / "clips-a" / FILES[1])
        assert served_bytes(client, resumed) == before
        assert client.app.state.registry.problems == []

        # The old folder deleted: version 1's clips are nowhere, so its URLs are not served
        # (404, never the new folder's file of the same name) and the dashboard says so.
        shutil.rmtree(tmp_path / "clips-a")
        until(lambda: client.app.state.registry.problems)
        (said,) = client.app.state.registry.problems
        assert said.startswith("pinned version 1: 3 of its clips are no longer in")
        assert "its sessions are no longer served them" in said
        for url in before:
            assert client.get(url).status_code == 404
        again = client.get(f"/api/participants/{first['token']}").json()
        assert {t["clip_url"].rsplit("/", 1)[1] for t in again["trials"]} == {"missing"}
        assert start(client)["version"] == 2  # the served version is whole: it takes newcomers

        # The served version's folder deleted too: it takes no newcomers, and says why.
        shutil.rmtree(tmp_path / "clips-b")
        until(lambda: any("takes no newcomers" in p for p in client.app.state.registry.problems))
        refused = client.post("/api/e/pinned/participants", json={"client_id": "x" * 12})
        assert refused.status_code == 403
        assert refused.json()["detail"][0]["msg"] == (
            "this study cannot be taken at the moment: its clips are not available"
        )
        page = client.get("/admin", headers={"Authorization": f"Bearer {TOKEN}"})
        assert "pinned version 2: 3 of its clips are no longer in" in page.text


@pytest.mark.slow
def test_a_version_recorded_by_another_process_is_served_its_pinned_clips(
    database_url, tmp_path, experiments_dir
):
    """Two workers on one database: the one that has not reloaded yet finds the clips of a
    version the other recorded (from the folder that version names) by their pinned names."""
    designs = site(tmp_path, experiments_dir)
    settings = Settings(database_url=database_url, experiments_dir=designs, watch_designs=False)
    with TestClient(create_app(settings)) as behind:
        assert version(behind) == 1
        (designs / "pinned.yaml").write_text(DESIGN.format(folder="../clips-b"))
        with app_client(database_url, designs, watch_designs=False) as ahead:
            newcomer = start(ahead)
            assert newcomer["version"] == 2
        assert version(behind) == 1  # it has not read the edit
        got = served_bytes(behind, newcomer)
        assert set(got.values()) == folder_bytes(tmp_path / "clips-b")


def test_a_version_recorded_before_pins_is_pinned_not_renumbered(
    database_url, tmp_path, experiments_dir
):
    """A database upgraded from before pins: its version (the design text's hash, no pins) is
    the one served, pinned the first time it is loaded, not a new version 2."""
    from perceptlab.server.store.db import make_engine
    from perceptlab.server.store.models import ExperimentVersion
    from sqlalchemy import update
    from sqlalchemy.orm import Session

    designs = site(tmp_path, experiments_dir)
    settings = Settings(database_url=database_url, experiments_dir=designs, watch_designs=False)
    with TestClient(create_app(settings)) as client:
        loaded = client.app.state.registry.get("pinned").loaded
        old = start(client)
    engine = make_engine(database_url)
    with Session(engine) as session, session.begin():  # as 0011 left it
        session.execute(
            update(ExperimentVersion).values(sha256=loaded.sha256, clip_pins=None, clip_dir=None)
        )
    with TestClient(create_app(settings)) as client:
        assert version(client) == 1
        assert set(served_bytes(client, old).values()) == folder_bytes(tmp_path / "clips-a")
    with Session(engine) as session:
        (stored,) = session.query(ExperimentVersion).all()
        assert stored.number == 1 and stored.clip_dir == str(tmp_path / "clips-a")
        assert sorted(stored.clip_pins) == sorted(FILES) and stored.sha256 != loaded.sha256
    engine.dispose()


@pytest.mark.slow
def test_publish_copies_every_versions_pinned_clips_from_the_folder_that_has_them(
    database_url, tmp_path, experiments_dir, monkeypatch, capsys
):
    """`perceptlab clips publish` after a move of `clips.dir`: a CDN must serve version 1's
    sessions the old folder's bytes under their names and newcomers the new folder's."""
    from perceptlab.server.cli import main
    from perceptlab.server.config import get_settings

    designs = site(tmp_path, experiments_dir)
    settings = Settings(database_url=database_url, experiments_dir=designs, watch_designs=False)
    with TestClient(create_app(settings)) as client:
        first = start(client)
    (designs / "pinned.yaml").write_text(DESIGN.format(folder="../clips-b"))
    with TestClient(create_app(settings)) as client:
        second = start(client)
    assert (first["version"], second["version"]) == (1, 2)
    monkeypatch.setenv("DATABASE_URL", database_url)
    get_settings.cache_clear()
    out = tmp_path / "cdn"
    assert main(["clips", "publish", "pinned", str(out), "--experiments", str(designs)]) == 0
    assert "6 clips (6 copied)" in capsys.readouterr().err
    for state in (first, second):
        for trial in state["trials"]:
            name = trial["clip_url"].rsplit("/", 1)[1]
            assert (out / "pinned" / name).is_file()
    published = {path.read_bytes() for path in (out / "pinned").iterdir()}
    assert published == folder_bytes(tmp_path / "clips-a") | folder_bytes(tmp_path / "clips-b")
