"""The wheel, installed as a user installs it (not editable), serves the demo from another folder.

The wheel is built from this checkout and installed with `--no-deps` into a fresh virtual
environment; its dependencies come from the test environment through a `.pth` line (a plain path
entry: the checkout's editable-install hook in that folder is *not* run, so every `perceptlab`
module below is the wheel's). Then, from an empty folder holding only a copied design, the
commands of the README: `stimuli build`, `db upgrade`, `serve`; the page, each script, module and
style sheet it names, a participant's start and a clip.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
import sysconfig
import time
import zipfile
from pathlib import Path

import httpx
import pytest
from helpers.paths import ROOT
from helpers.servers import free_port

pytestmark = pytest.mark.slow  # builds the wheel and installs it in a new virtual environment


def _run(*command: str | Path, cwd: Path, env: dict[str, str] | None = None) -> str:
    done = subprocess.run(
        [str(part) for part in command],
        cwd=cwd,
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
        check=False,
    )
    assert done.returncode == 0, f"{command} failed:\n{done.stdout}\n{done.stderr}"
    return done.stdout + done.stderr


# What the build leaves out of its copy of the checkout: what is not the source (as in
# .dockerignore) and the checkout's own build output.
NOT_SOURCE = [".git", ".venv", "node_modules", "build", "*.egg-info", "site", "__pycache__"]
NOT_SOURCE += [".pytest_cache", ".hypothesis", ".ruff_cache", "clips", "plots", "perceptlab.db*"]


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("wheel")
    # Built from a copy of the checkout: setuptools writes build/ and perceptlab.egg-info where
    # it builds, and would pack what an earlier build left in build/ (a module since removed).
    source = tmp_path_factory.mktemp("source") / "perceptlab"
    shutil.copytree(ROOT, source, ignore=shutil.ignore_patterns(*NOT_SOURCE))
    # No build isolation: the build backend comes from the test environment (no downloads).
    _run(sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-w", out, ".",
         cwd=source)  # fmt: skip
    (found,) = out.glob("perceptlab-*.whl")
    return found


@pytest.fixture(scope="module")
def installed(wheel, tmp_path_factory) -> Path:
    """A fresh venv with the wheel; returns its bin folder."""
    venv = tmp_path_factory.mktemp("venv")
    _run(sys.executable, "-m", "venv", "--without-pip", venv, cwd=venv)
    python = venv / "bin" / "python"
    purelib = Path(
        subprocess.check_output(
            [python, "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"], text=True
        ).strip()
    )
    (purelib / "test-dependencies.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    _run(sys.executable, "-m", "pip", "--python", python, "install", "--no-deps", "--no-index",
         wheel, cwd=venv)  # fmt: skip
    return venv / "bin"


def test_the_wheel_holds_one_top_level_package_and_its_data(wheel) -> None:
    names = zipfile.ZipFile(wheel).namelist()
    tops = {name.split("/")[0] for name in names if not name.split("/")[0].endswith(".dist-info")}
    assert tops == {"perceptlab"}
    for data in [
        "perceptlab/web/templates/experiment.html",
        "perceptlab/web/static/main.js",
        "perceptlab/web/static/session.js",
        "perceptlab/web/static/style.css",
        "perceptlab/web/static/favicon.svg",
        "perceptlab/stimuli/data/eyelid_synthetic.csv.gz",
        "perceptlab/stimuli/mesh/hm08/data/hm08_head.npz",
        "perceptlab/stimuli/mesh/hm08/data/LICENSE.md",
        "perceptlab/stimuli/mesh/hm08/data/PROVENANCE.md",
        "perceptlab/migrations/env.py",
        "perceptlab/migrations/script.py.mako",
    ]:
        assert data in names
    assert any(name.startswith("perceptlab/migrations/versions/0001") for name in names)


def test_installed_wheel_serves_the_demo_from_another_folder(installed, tmp_path) -> None:
    work = tmp_path / "study"
    (work / "experiments").mkdir(parents=True)
    for name in ("demo.yaml", "demo.csv", "blink-duration-2afc.yaml"):
        shutil.copy(ROOT / "experiments" / name, work / "experiments" / name)
    env = {
        key: value
        for key, value in os.environ.items()
        if not key.startswith(("PERCEPTLAB_", "DATABASE_URL", "PYTHON"))
    }
    env["DATABASE_URL"] = f"sqlite:///{work / 'study.db'}"
    perceptlab = installed / "perceptlab"

    where = _run(installed / "python", "-c", "import perceptlab; print(perceptlab.__file__)",
                 cwd=work, env=env)  # fmt: skip
    assert str(installed.parent) in where and str(ROOT) not in where

    _run(perceptlab, "stimuli", "build", "--quiet", "experiments/demo.yaml", cwd=work, env=env)
    assert (work / "stimuli" / "clips" / "demo" / "manifest.csv").is_file()
    _run(perceptlab, "db", "upgrade", cwd=work, env=env)

    port = free_port()
    server = subprocess.Popen(
        [perceptlab, "serve", "--port", str(port)],
        cwd=work,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    base = f"http://127.0.0.1:{port}"
    try:
        page = _wait_for(base + "/e/demo", server)
        assert page.status_code == 200
        assert page.headers["content-type"].startswith("text/html")
        _check_assets(base, page.text)
        started = httpx.post(base + "/api/e/demo/participants", json={"client_id": "wheel-user"})
        assert started.status_code == 200, started.text
        trials = started.json()["trials"]
        assert len(trials) == 20
        clip = httpx.get(base + trials[0]["clip_url"])
        assert clip.status_code == 200 and clip.headers["content-type"] == "video/mp4"
        assert len(clip.content) > 1000
        _check_clips_rendered_on_demand(base, work)
    finally:
        server.terminate()
        output, _ = server.communicate(timeout=10)
    assert "Traceback" not in output, output


def _check_clips_rendered_on_demand(base: str, work: Path) -> None:
    """The adaptive demo's first trial, its two clips rendered on demand by the installed
    package's render workers (nothing was built for it)."""
    start = {"client_id": "wheel-adaptive", "resume_secret": "w" * 32}
    deadline = time.monotonic() + 60
    while True:  # a 503 (clips being prepared) is retried, as the page does
        reply = httpx.post(base + "/api/e/blink-duration-2afc/participants", json=start)
        if reply.status_code == 200 or time.monotonic() > deadline:
            break
        assert reply.status_code == 503, reply.text
        time.sleep(1)
    assert reply.status_code == 200, reply.text
    trial = reply.json()["trials"][0]
    assert len(trial["clip_urls"]) == 2
    for url in trial["clip_urls"]:
        clip = httpx.get(base + url)
        assert clip.status_code == 200 and clip.content[4:8] == b"ftyp"
    rendered = list((work / "stimuli" / "clips" / "blink-duration-2afc" / "adaptive").glob("*.mp4"))
    assert len(rendered) >= 2


def _wait_for(url: str, server: subprocess.Popen) -> httpx.Response:
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        if server.poll() is not None:
            pytest.fail(f"perceptlab serve exited:\n{server.stdout.read()}")
        try:
            return httpx.get(url, timeout=2)
        except httpx.HTTPError:
            time.sleep(0.3)
    pytest.fail("perceptlab serve did not answer within 60 s")


def _check_assets(base: str, html: str) -> None:
    """Every script and style sheet the page names, and every module those scripts import."""
    pending = re.findall(r'<script[^>]+src="([^"]+)"', html)
    styles = re.findall(r'<link[^>]+rel="stylesheet"[^>]+href="([^"]+)"', html)
    assert pending and styles, "the page names no script or no style sheet"
    for href in styles:
        reply = httpx.get(base + href)
        assert reply.status_code == 200 and reply.headers["content-type"].startswith("text/css")
    seen: set[str] = set()
    while pending:
        src = pending.pop()
        if src in seen:
            continue
        seen.add(src)
        reply = httpx.get(base + src)
        assert reply.status_code == 200, src
        assert "javascript" in reply.headers["content-type"], src
        folder = src.rsplit("/", 1)[0]
        for module in re.findall(r'(?:import|from)\s*["\'](\./[^"\']+)["\']', reply.text):
            pending.append(f"{folder}/{module.removeprefix('./')}")
    assert len(seen) >= 3, f"expected the page's modules to be followed, saw {sorted(seen)}"
