"""Designs and clips picked up while serving: the folder is watched, and the dashboard (or a
program) can ask for a reload. Every change of a design is a new version; a participant keeps
the version they started on."""

from __future__ import annotations

import shutil
import time
import uuid
from pathlib import Path

import pytest
from helpers.clips import build_design_clips
from helpers.taking_part import app_client
from perceptlab.stimuli.pipeline.build_lock import building

TOKEN = "t0ken-for-the-hot-reload-tests"
BEARER = {"Authorization": f"Bearer {TOKEN}"}
DESIGN = """\
slug: reload-test
title: {title}
consent: Test consent.
instructions: Rate each clip.
scale: {{type: likert, points: 7}}
factors:
  - {{name: profile, levels: [model, linear, ease]}}
stimuli:
  - {{id: r-model, file: r-model.mp4, levels: {{profile: model}}}}
  - {{id: r-linear, file: r-linear.mp4, levels: {{profile: linear}}}}
  - {{id: r-ease, file: r-ease.mp4, levels: {{profile: ease}}}}
clips: {{dir: clips/reload-test}}
"""


def folder_with_design(tmp_path: Path, title: str = "Reload test") -> Path:
    folder = tmp_path / "experiments"
    folder.mkdir()
    (folder / "reload-test.yaml").write_text(DESIGN.format(title=title))
    return folder


def until(check, seconds: float = 20.0):
    """Poll `check` until it returns something true (the watcher works in the background)."""
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        found = check()
        if found:
            return found
        time.sleep(0.1)
    raise AssertionError(f"not within {seconds} s")


def start(client) -> dict:
    reply = client.post("/api/e/reload-test/participants", json={"client_id": uuid.uuid4().hex})
    assert reply.status_code == 200, reply.text
    return reply.json()


@pytest.mark.slow
def test_a_clip_built_while_serving_becomes_playable_without_restart(sqlite_url, tmp_path):
    folder = folder_with_design(tmp_path)
    with app_client(sqlite_url, folder, admin_token=TOKEN) as client:
        # Its clips are not built: not served, and the dashboard says why.
        assert client.get("/api/e/reload-test/config").status_code == 404
        assert "clip file not found" in " ".join(client.app.state.registry.problems)
        build_design_clips(folder / "reload-test.yaml")  # as `perceptlab stimuli build` does
        until(lambda: client.get("/api/e/reload-test/config").status_code == 200)
        assert client.get("/api/e/reload-test/config").json()["version"] == 1
        assert client.app.state.registry.problems == []
        state = start(client)
        clip = client.get(state["trials"][0]["clip_url"])
        assert clip.status_code == 200 and clip.headers["content-type"] == "video/mp4"
        assert clip.content[4:8] == b"ftyp"  # an MP4 file
        # Clips rebuilt while serving with other bytes are a new version, whose newcomers get
        # them under their new (content) names; the started session keeps its URLs and bytes
        # (the folder kept a copy): here r-model.mp4 is rebuilt with r-linear's frames.
        clips = folder / "clips" / "reload-test"
        names = {t["clip_url"]: client.get(t["clip_url"]).content for t in state["trials"]}
        assert len(names) == 3
        (clips / "r-model.mp4").write_bytes((clips / "r-linear.mp4").read_bytes())
        until(lambda: client.get("/api/e/reload-test/config").json()["version"] == 2)
        now = {t["clip_url"] for t in start(client)["trials"]}
        assert len(now) == 2 and now < set(names)
        kept = client.get(f"/api/participants/{state['token']}").json()["trials"]
        assert {t["clip_url"]: client.get(t["clip_url"]).content for t in kept} == names
        assert client.app.state.registry.problems == []


@pytest.mark.slow
def test_clips_written_while_a_build_holds_the_folder_are_served_once_it_ends(sqlite_url, tmp_path):
    """A build renders every clip, then pads them all to one size: a server that took the clips
    in between would serve a version that exists for a moment (the clips' sizes telling their
    levels apart), then the padded one. While a build holds the folder it is not read; the
    watcher reads it a tick after the build ends, with no further change to the files."""
    ready = tmp_path / "ready"  # the clips, built elsewhere first
    ready.mkdir()
    build_design_clips(folder_with_design(ready) / "reload-test.yaml")
    folder = folder_with_design(tmp_path)
    clips = folder / "clips" / "reload-test"
    with app_client(sqlite_url, folder, admin_token=TOKEN) as client:
        assert client.get("/api/e/reload-test/config").status_code == 404
        with building(clips):  # as build_clips holds it while it writes
            built = ready / "experiments" / "clips" / "reload-test"
            shutil.copytree(built, clips, dirs_exist_ok=True)
            until(lambda: client.app.state.registry.deferred)
            time.sleep(1.5)  # more than a tick and the watcher's debounce
            assert client.get("/api/e/reload-test/config").status_code == 404
            assert "clips being built in" in client.app.state.registry.deferred[0]
        until(lambda: client.get("/api/e/reload-test/config").status_code == 200, seconds=5)
        assert client.get("/api/e/reload-test/config").json()["version"] == 1
        assert client.app.state.registry.problems == client.app.state.registry.deferred == []


@pytest.mark.slow
def test_an_edited_design_is_a_new_version_and_started_participants_keep_theirs(
    sqlite_url, tmp_path
):
    folder = folder_with_design(tmp_path)
    build_design_clips(folder / "reload-test.yaml")
    with app_client(sqlite_url, folder, admin_token=TOKEN) as client:
        before = start(client)
        assert before["version"] == 1
        (folder / "reload-test.yaml").write_text(DESIGN.format(title="Reload test, edited"))
        until(lambda: client.get("/api/e/reload-test/config").json()["version"] == 2)
        assert client.get("/api/e/reload-test/config").json()["texts"]["title"] == (
            "Reload test, edited"
        )
        after = start(client)
        assert after["version"] == 2
        kept = client.get(f"/api/participants/{before['token']}").json()
        assert kept["version"] == 1
        own = client.get(f"/api/participants/{before['token']}/config").json()
        assert own["texts"]["title"] == "Reload test"
        # A broken edit keeps the last good version serving, and says what is wrong.
        (folder / "reload-test.yaml").write_text("slug: reload-test\ntitle: [unclosed\n")
        until(lambda: client.app.state.registry.problems)
        assert "reload-test.yaml:3:1: YAML syntax" in client.app.state.registry.problems[0]
        assert client.get("/api/e/reload-test/config").json()["version"] == 2
        versions = client.get("/admin/e/reload-test", headers=BEARER).json()["versions"]
        assert [v["number"] for v in versions] == [1, 2]


@pytest.mark.slow
def test_the_reload_action_without_the_watcher(sqlite_url, tmp_path):
    folder = folder_with_design(tmp_path)
    build_design_clips(folder / "reload-test.yaml")
    with app_client(sqlite_url, folder, admin_token=TOKEN, watch_designs=False) as client:
        assert client.get("/api/e/reload-test/config").json()["version"] == 1
        (folder / "reload-test.yaml").write_text(DESIGN.format(title="Edited"))
        time.sleep(1.0)  # long enough for a watcher, were one running
        assert client.get("/api/e/reload-test/config").json()["version"] == 1
        assert client.post("/admin/reload").status_code == 401
        reply = client.post("/admin/reload", headers=BEARER)
        assert reply.json() == {"changed": ["reload-test"], "problems": []}
        assert client.get("/api/e/reload-test/config").json()["version"] == 2
        again = client.post("/admin/reload", headers=BEARER).json()
        assert again["changed"] == []  # the same text is the same version


@pytest.mark.slow
def test_clips_built_into_a_folder_created_after_the_server_started_are_picked_up(
    sqlite_url, tmp_path
):
    """The clip folder outside the designs folder (as `../stimuli/clips/SLUG` is by default),
    missing when the server starts: it is watched once it appears."""
    folder = tmp_path / "experiments"
    folder.mkdir()
    design = DESIGN.format(title="Late clips").replace("dir: clips/", "dir: ../late/")
    (folder / "reload-test.yaml").write_text(design)
    with app_client(sqlite_url, folder, admin_token=TOKEN) as client:
        assert client.get("/api/e/reload-test/config").status_code == 404
        assert not (tmp_path / "late").exists()
        build_design_clips(folder / "reload-test.yaml")  # creates late/reload-test/ and fills it
        until(lambda: client.get("/api/e/reload-test/config").status_code == 200, seconds=10)
        assert client.app.state.registry.problems == []
        clip = client.get(start(client)["trials"][0]["clip_url"])
        assert clip.status_code == 200 and clip.content[4:8] == b"ftyp"
