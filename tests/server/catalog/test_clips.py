"""Clips under content-addressed names: no clip URL or served file names a level, only the files
a design names are served, HEAD/ETag/304/immutable caching and ranges work, and
`perceptlab clips publish` writes what a CDN must serve under the names participants are given."""

from __future__ import annotations

import hashlib
import os
import re
import shutil
import struct
import uuid
from pathlib import Path

import pytest
from fastapi.testclient import TestClient
from helpers.paths import EXPERIMENTS
from perceptlab.server.catalog.clips import mp4_seconds
from perceptlab.server.config import Settings
from perceptlab.server.design.loading import load_design
from perceptlab.server.http.app import create_app

# the eight thesis designs: not the demo, nor the 2AFC designs (choice trials, not in the thesis)
THESIS = sorted(
    path.stem
    for path in EXPERIMENTS.glob("*.yaml")
    if path.stem != "demo" and not path.stem.endswith("-2afc")
)
NAME = re.compile(r"[0-9a-f]{32}\.mp4")


def digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()[:32]


def words(design) -> set[str]:
    """What a URL must not say: every level, stimulus id and clip file name (and its stem)."""
    said = {level for factor in design.factors for level in factor.levels}
    for stimulus in design.every_stimulus:
        said |= {stimulus.id, stimulus.file, Path(stimulus.file).stem}
    return said


class Checker:
    """Checks clip URLs against one design's clip files."""

    def __init__(self, design, clip_dir: Path) -> None:
        self.design = design
        self.files = {digest(clip_dir / s.file): clip_dir / s.file for s in design.every_stimulus}

    def __call__(self, url: str, base: str = "") -> Path:
        return check_opaque(url, self.design, self.files, base)


def check_opaque(url: str, design, files: dict[str, Path], base: str = "") -> Path:
    """The clip URL is BASE/e/SLUG/clips/<the first 32 hex digits of the SHA-256 of one of the
    design's files (`files`, by hash)>.mp4; return that file. A hash is a function of the bytes
    alone, so a level made of hex digits (e.g. duration "13") may occur in it by chance but
    cannot be encoded in it; every other level, stimulus id and file name must not occur."""
    slug = design.slug
    prefix = f"{base}/e/{slug}/clips/" if not base else f"{base}/{slug}/"
    assert url.startswith(prefix), url
    name = url.removeprefix(prefix)
    assert NAME.fullmatch(name), url
    assert name[:32] in files, f"{url} is not the content hash of a clip of {slug}"
    for word in words(design):
        if not re.fullmatch(r"[0-9a-f]+", word.lower()):
            assert word.lower() not in name.lower(), (url, word)
    return files[name[:32]]


def start(client, slug: str, **extra) -> dict:
    body = {"client_id": uuid.uuid4().hex, **extra}
    reply = client.post(f"/api/e/{slug}/participants", json=body)
    assert reply.status_code == 200, reply.text
    return reply.json()


@pytest.fixture
def demo_client(sqlite_url, experiments_dir):
    settings = Settings(database_url=sqlite_url, experiments_dir=experiments_dir)
    with TestClient(create_app(settings)) as client:
        yield client


def clip_dir_of(client, slug: str) -> Path:
    return client.app.state.registry.get(slug).loaded.clip_dir


def test_no_clip_url_or_served_file_names_a_level_practice_and_catch_included(demo_client):
    for slug in ("demo", "quality-test"):  # practice clips in the demo, a catch clip in the other
        design = demo_client.app.state.registry.get(slug).design
        clip_dir = clip_dir_of(demo_client, slug)
        state, check = start(demo_client, slug), Checker(design, clip_dir)
        served = set()
        for trial in state["trials"]:
            file = check(trial["clip_url"])
            reply = demo_client.get(trial["clip_url"])
            assert reply.status_code == 200 and reply.content == file.read_bytes()
            assert reply.headers["content-type"] == "video/mp4"
            assert "content-disposition" not in reply.headers
            for word in words(design) - {level for f in design.factors for level in f.levels}:
                assert all(word not in value for value in reply.headers.values()), word
            served.add(trial["clip_url"])
        # Every clip is used; identical files (the two placeholder practice clips) share a name.
        assert len(served) == len(check.files)
    # The manifest the build wrote records the full SHA-256: the name is its first 32 digits.
    manifest = (clip_dir_of(demo_client, "demo") / "manifest.csv").read_text().splitlines()
    header = manifest[0].split(",")
    row = dict(zip(header, manifest[1].split(","), strict=False))
    library = demo_client.app.state.registry.clips("demo")
    assert library.name(row["file"]) == row["sha256"][:32] + ".mp4"
    # The duration in the MP4 header is the manifest's frames / fps (36 / 30 = 1.2 s).
    path = clip_dir_of(demo_client, "demo") / row["file"]
    assert mp4_seconds(path) == pytest.approx(int(row["frames"]) / int(row["fps"]))


@pytest.mark.slow
def test_only_the_files_a_design_names_are_served(demo_client):
    clip_dir = clip_dir_of(demo_client, "demo")
    stray = clip_dir / "notes.mp4"  # a file in the folder that no design names
    stray.write_bytes(b"\0\0\0\x08free")
    try:
        refused = ["manifest.csv", "model-9-1.csv", "model-9-1.mp4", "notes.mp4", "missing"]
        for other in ("manifest.csv", "model-9-1.csv", "notes.mp4"):  # not even by content hash
            refused.append(digest(clip_dir / other) + Path(other).suffix)
        refused.append("0" * 32 + ".mp4")
        for name in refused:
            for method in ("GET", "HEAD"):
                reply = demo_client.request(method, f"/e/demo/clips/{name}")
                assert reply.status_code == 404, (method, name)
        assert demo_client.get("/e/demo/clips/../demo.yaml").status_code == 404
    finally:
        stray.unlink()


@pytest.mark.slow
def test_head_etag_304_immutable_caching_and_ranges(demo_client):
    url = start(demo_client, "demo")["trials"][0]["clip_url"]
    data = demo_client.get(url).content
    head = demo_client.head(url)
    assert head.status_code == 200 and head.content == b""
    assert int(head.headers["content-length"]) == len(data)
    tag = head.headers["etag"]
    assert tag == f'"{url.rsplit("/", 1)[1][:32]}"'
    assert head.headers["cache-control"] == "public, max-age=31536000, immutable"
    for offered in (tag, f"W/{tag}", f'"other", {tag}', "*"):
        again = demo_client.get(url, headers={"If-None-Match": offered})
        assert again.status_code == 304 and again.content == b"", offered
        assert again.headers["etag"] == tag
    assert demo_client.get(url, headers={"If-None-Match": '"other"'}).status_code == 200
    part = demo_client.get(url, headers={"Range": "bytes=100-199"})
    assert part.status_code == 206 and part.content == data[100:200]
    assert part.headers["content-range"] == f"bytes 100-199/{len(data)}"
    assert demo_client.get(url, headers={"Range": f"bytes={len(data) + 5}-"}).status_code == 416


def variant(base: bytes) -> bytes:
    """A distinct, valid MP4: the clip plus a top-level `free` box of random bytes, which
    players skip (ISO/IEC 14496-12, 8.1.2)."""
    payload = os.urandom(16)
    return base + struct.pack(">I4s", 8 + len(payload), b"free") + payload


@pytest.fixture
def thesis_site(tmp_path, experiments_dir) -> Path:
    """The eight thesis designs as shipped, each clip a distinct valid MP4 (rendering all 831
    would take minutes), with a manifest and a curve CSV per clip, as `stimuli build` leaves."""
    base = (experiments_dir.parent / "stimuli" / "clips" / "demo" / "practice-1.mp4").read_bytes()
    folder = tmp_path / "experiments"
    folder.mkdir()
    for slug in THESIS:
        for suffix in (".yaml", ".csv"):
            shutil.copy(EXPERIMENTS / f"{slug}{suffix}", folder)
        loaded = load_design(folder / f"{slug}.yaml", check_files=False)
        loaded.clip_dir.mkdir(parents=True)
        lines = ["stimulus,file,levels"]
        for stimulus in loaded.design.every_stimulus:
            (loaded.clip_dir / stimulus.file).write_bytes(variant(base))
            (loaded.clip_dir / stimulus.file).with_suffix(".csv").write_text("frame,blink\n0,0\n")
            lines.append(f"{stimulus.id},{stimulus.file},{dict(stimulus.levels)}")
        (loaded.clip_dir / "manifest.csv").write_text("\n".join(lines) + "\n")
    return folder


@pytest.mark.slow
def test_the_thesis_designs_serve_every_clip_under_its_content_hash(sqlite_url, thesis_site):
    settings = Settings(database_url=sqlite_url, experiments_dir=thesis_site)
    with TestClient(create_app(settings)) as client:
        assert client.app.state.registry.slugs() == THESIS
        for slug in THESIS:
            design = client.app.state.registry.get(slug).design
            clip_dir, check = clip_dir_of(client, slug), Checker(design, clip_dir_of(client, slug))
            for trial in start(client, slug, pilot=True)["trials"]:  # some are panel designs
                check(trial["clip_url"])
            library = client.app.state.registry.clips(slug)
            assert len(library.clips()) == len({s.file for s in design.every_stimulus})
            for clip in library.clips():
                url = f"/e/{slug}/clips/{clip.name}"
                assert check(url) == clip.path
                assert client.head(url).status_code == 200
            for other in ("manifest.csv", design.stimuli[0].file.replace(".mp4", ".csv")):
                assert client.get(f"/e/{slug}/clips/{other}").status_code == 404
                name = digest(clip_dir / other) + ".csv"
                assert client.get(f"/e/{slug}/clips/{name}").status_code == 404


def small_site(tmp_path: Path, experiments_dir: Path, stimuli: list[str]) -> Path:
    """A design of a few real clips (copied from the demo's) in a folder of its own."""
    folder = tmp_path / "small"
    clips = folder / "clips"
    clips.mkdir(parents=True, exist_ok=True)
    demo = experiments_dir.parent / "stimuli" / "clips" / "demo"
    rows = []
    for name in stimuli:
        if not (clips / f"{name}.mp4").exists():
            shutil.copy(demo / f"{name}.mp4", clips / f"{name}.mp4")
        profile = name.split("-")[0]
        rows.append(f"  - {{id: {name}, file: {name}.mp4, levels: {{profile: {profile}}}}}")
    (folder / "small.yaml").write_text(
        "slug: small\ntitle: Small\nscale: {type: likert, points: 7}\n"
        "factors: [{name: profile, levels: [model, linear, ease]}]\n"
        "stimuli:\n" + "\n".join(rows) + "\nclips: {dir: clips}\n"
    )
    return folder


def test_a_clip_rebuilt_while_serving_gets_a_new_name(sqlite_url, tmp_path, experiments_dir):
    folder = small_site(tmp_path, experiments_dir, ["model-9-1", "linear-9-1"])
    with TestClient(
        create_app(Settings(database_url=sqlite_url, experiments_dir=folder))
    ) as client:
        library = client.app.state.registry.clips("small")
        old = library.name("model-9-1.mp4")
        before = client.get(f"/e/small/clips/{old}")
        assert before.status_code == 200
        clip = folder / "clips" / "model-9-1.mp4"
        clip.write_bytes(variant(clip.read_bytes()))  # rebuilt: other bytes under the same file
        new = library.name("model-9-1.mp4")
        assert new != old and new == digest(clip) + ".mp4"
        assert client.get(f"/e/small/clips/{new}").content == clip.read_bytes()
        # The old name keeps its bytes, for the sessions of the version that pinned them.
        assert client.get(f"/e/small/clips/{old}").content == before.content != clip.read_bytes()


def test_clips_of_an_older_version_are_still_served(sqlite_url, tmp_path, experiments_dir):
    folder = small_site(tmp_path, experiments_dir, ["model-9-1", "linear-9-1"])
    settings = Settings(database_url=sqlite_url, experiments_dir=folder)
    with TestClient(create_app(settings)) as client:
        old = start(client, "small")
    small_site(tmp_path, experiments_dir, ["model-9-1", "ease-9-1"])  # v2 drops linear-9-1
    with TestClient(create_app(settings)) as client:
        files = {clip.file for clip in client.app.state.registry.clips("small").clips()}
        assert {"linear-9-1.mp4", "ease-9-1.mp4"} <= files
        resumed = client.get(f"/api/participants/{old['token']}").json()
        assert [t["clip_url"] for t in resumed["trials"]] == [t["clip_url"] for t in old["trials"]]
        for trial in resumed["trials"]:
            assert client.get(trial["clip_url"]).status_code == 200


def cli(capsys, *args: str) -> tuple[int, str, str]:
    """`perceptlab ARGS` in this process (the settings read from the environment)."""
    from perceptlab.server.cli import main
    from perceptlab.server.config import get_settings

    get_settings.cache_clear()
    code = main(list(args))
    out = capsys.readouterr()
    return code, out.out, out.err


@pytest.mark.slow
def test_publish_writes_what_the_cdn_serves_under_the_names_participants_get(
    sqlite_url, experiments_dir, tmp_path, monkeypatch, capsys
):
    monkeypatch.setenv("DATABASE_URL", sqlite_url)
    out, where = tmp_path / "cdn", ["--experiments", str(experiments_dir)]
    code, printed, _ = cli(capsys, "clips", "publish", "demo", str(out), *where, "--print-map")
    assert code == 0
    mapping = dict(line.split("\t") for line in printed.splitlines())
    loaded = load_design(experiments_dir / "demo.yaml")
    assert set(mapping) == {s.file for s in loaded.design.every_stimulus}
    assert sorted(p.name for p in (out / "demo").iterdir()) == sorted(set(mapping.values()))
    for file, name in mapping.items():
        assert (out / "demo" / name).read_bytes() == (loaded.clip_dir / file).read_bytes()
    base = "https://cdn.example.org/clips"
    settings = Settings(
        database_url=sqlite_url, experiments_dir=experiments_dir, clip_base_url=base
    )
    check = Checker(loaded.design, loaded.clip_dir)
    with TestClient(create_app(settings)) as client:
        for trial in start(client, "demo")["trials"]:
            check(trial["clip_url"], base=base)
            assert trial["clip_url"].removeprefix(f"{base}/demo/") in mapping.values()
    code, _, said = cli(capsys, "clips", "publish", "demo", str(out), *where)
    assert code == 0 and "(0 copied)" in said  # nothing changed, nothing copied again
    code, _, said = cli(capsys, "clips", "publish", "demo", *where)
    assert code == 1 and "give the folder" in said
