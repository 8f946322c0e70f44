"""Nothing in a clip's headers or size tells its condition: no ``Last-Modified`` (the build order
is the stimuli's order), the ETag is the content hash and ``If-Range`` is compared with it, and
the demo's clips, as built, are all one size, so ``Content-Length`` separates none of its levels."""

from __future__ import annotations

from collections import defaultdict

import pytest
from fastapi.testclient import TestClient
from perceptlab.server.config import Settings
from perceptlab.server.design.loading import load_design
from perceptlab.server.http.app import create_app


@pytest.fixture
def demo(sqlite_url, experiments_dir):
    settings = Settings(database_url=sqlite_url, experiments_dir=experiments_dir)
    with TestClient(create_app(settings)) as client:
        yield client


def test_the_demo_clips_sizes_separate_no_level(experiments_dir):
    loaded = load_design(experiments_dir / "demo.yaml")
    design = loaded.design
    for factor in design.factors:
        sizes = defaultdict(set)
        for stimulus in design.stimuli:
            sizes[stimulus.levels[factor.name]].add(
                (loaded.clip_dir / stimulus.file).stat().st_size
            )
        assert set(sizes) == set(factor.levels)
        # Every level has the very same sizes as every other: here a single one.
        assert len({frozenset(found) for found in sizes.values()}) == 1, (factor.name, sizes)
    every = {(loaded.clip_dir / s.file).stat().st_size for s in design.every_stimulus}
    assert len(every) == 1, every  # practice clips too


def test_served_clips_have_no_last_modified_and_one_length(demo):
    state = demo.post("/api/e/demo/participants", json={"client_id": "c" * 16}).json()
    lengths = set()
    for trial in state["trials"]:  # every stimulus of the demo, and its practice clips
        head = demo.head(trial["clip_url"])
        assert head.status_code == 200
        assert "last-modified" not in head.headers
        assert head.headers["etag"] == f'"{trial["clip_url"].rsplit("/", 1)[1][:32]}"'
        lengths.add(int(head.headers["content-length"]))
    assert len(state["trials"]) > 1 and len(lengths) == 1, lengths

    url = state["trials"][0]["clip_url"]
    data = demo.get(url).content
    tag = demo.head(url).headers["etag"]
    # A range still works, and If-Range with the ETag keeps it; with anything else (a date, as
    # a client that had seen a Last-Modified would send) the whole clip comes back.
    part = demo.get(url, headers={"Range": "bytes=10-19", "If-Range": tag})
    assert part.status_code == 206 and part.content == data[10:20]
    dated = demo.get(
        url, headers={"Range": "bytes=10-19", "If-Range": "Wed, 21 Oct 2015 07:28:00 GMT"}
    )
    assert dated.status_code == 200 and dated.content == data
    again = demo.get(url, headers={"If-None-Match": tag})
    assert again.status_code == 304 and "last-modified" not in again.headers
