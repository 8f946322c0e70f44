"""The replication bundle (`perceptlab bundle SLUG -o DIR`, `server/data/bundle.py`): its files,
the Psych-DS rules, the panel's ids left out, the clip manifest, the lock, the zip.

The studies are simulated participants stored as the server stores them, with three the analysis
leaves out (helpers/bundles.py); test_bundle_r.py runs the bundle's analysis.R on such studies.
"""

from __future__ import annotations

import csv
import io
import json
import subprocess
import sys
import zipfile

import pytest
from helpers.bundles import PANEL_ID, bundle_of, stored_study
from helpers.paths import EXPERIMENTS
from helpers.psychds import psychds_problems
from perceptlab.server.data.bundle import files, write_bundle
from perceptlab.server.design.loading import load_design
from perceptlab.server.store.db import make_engine, make_sessionmaker


@pytest.fixture(scope="module")
def demo(tmp_path_factory):
    """The demo's bundle, as a folder, from 8 simulated participants (and three left out)."""
    root = tmp_path_factory.mktemp("bundle")
    url = f"sqlite:///{root / 'data.db'}"
    slug = stored_study(url, "demo", participants=8)
    return url, slug, write_bundle(bundle_of(url, slug), root / "bundle")


def test_the_bundle_is_a_psych_ds_dataset_with_its_materials(demo):
    _, _, out = demo
    assert psychds_problems(out) == []
    for path in ("README.md", "materials/design-v1.yaml", "materials/clips.csv",
                 "preregistration/lock.json", "analysis/exclusions.csv", "analysis/report.html",
                 "analysis/numbers.tsv", "analysis/analysis.R",
                 "analysis/results.json"):  # fmt: skip
        assert (out / path).is_file(), path
    stored = (out / "materials/design-v1.yaml").read_text()  # the YAML, then the stimulus CSV
    assert stored.startswith((EXPERIMENTS / "demo.yaml").read_text())
    assert (EXPERIMENTS / "demo.csv").read_text() in stored
    readme = (out / "README.md").read_text()
    assert "Rscript analysis/analysis.R" in readme and "afex 1.2.1" in readme


def test_the_exclusions_say_who_was_left_out_and_why(demo):
    _, _, out = demo
    rows = list(csv.DictReader(io.StringIO((out / "analysis/exclusions.csv").read_text())))
    assert [row["reason"] for row in rows] == [
        "session not completed",
        "excluded by the experimenter: reported a broken screen",
        "rated a clip that had not played to its end",
    ]
    result = json.loads((out / "analysis/results.json").read_text())
    assert result["meta"]["n_participants"] == 8  # the report analysed the others


def test_no_panel_id_is_in_the_bundle_unless_asked_for(demo, tmp_path):
    url, slug, out = demo
    for path in out.rglob("*"):
        if path.is_file():
            assert PANEL_ID.encode() not in path.read_bytes(), path
    kept = files(bundle_of(url, slug, with_panel_ids=True))
    responses = next(v for k, v in kept.items() if "responses" in k)
    assert b"client_id" in responses and PANEL_ID.encode() in responses


def test_the_clip_manifest_lists_each_versions_pinned_hashes(demo):
    _, _, out = demo
    rows = list(csv.DictReader(io.StringIO((out / "materials/clips.csv").read_text())))
    design = load_design(EXPERIMENTS / "demo.yaml", check_files=False).design
    assert len(rows) == len({s.file for s in design.every_stimulus})
    first = rows[0]
    assert first["version"] == "1" and len(first["sha256_128"]) == 32
    assert first["published_name"] == first["sha256_128"] + ".mp4"


def test_the_lock_file_says_whether_the_analysis_follows_it(demo, tmp_path):
    url, slug, out = demo
    assert json.loads((out / "preregistration/lock.json").read_text())["lock"] is None
    from perceptlab.server.planning.lock import lock

    with make_sessionmaker(make_engine(url))() as session:
        entry = lock(session, slug)
    locked = json.loads(files(bundle_of(url, slug))["preregistration/lock.json"])
    assert locked["lock"]["sha256"] == entry.sha256
    assert locked["follows_lock"]["matches"] is True


@pytest.mark.slow  # a command in a subprocess
def test_the_command_writes_a_zip(demo, tmp_path):
    url, slug, _ = demo
    target = tmp_path / "demo-bundle.zip"
    env = {"DATABASE_URL": url, "PATH": "/usr/bin:/bin"}
    done = subprocess.run(
        [sys.executable, "-m", "perceptlab", "bundle", slug, "-o", str(target)],
        capture_output=True, text=True, env=env, check=False,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    with zipfile.ZipFile(target) as archive:
        names = set(archive.namelist())
    assert "demo-bundle/analysis/analysis.R" in names
    assert "demo-bundle/dataset_description.json" in names


def test_the_clips_come_along_under_their_published_names_when_asked(tmp_path):
    url = f"sqlite:///{tmp_path / 'data.db'}"
    slug = stored_study(url, "demo", participants=2, clips=tmp_path / "clips")
    out = write_bundle(bundle_of(url, slug, with_clips=True), tmp_path / "demo-bundle.zip")
    with zipfile.ZipFile(out) as archive:
        names = set(archive.namelist())
        manifest = archive.read("demo-bundle/materials/clips.csv").decode()
        rows = list(csv.DictReader(io.StringIO(manifest)))
        assert rows and {row["in_bundle"] for row in rows} == {"true"}
        for row in rows:  # each clip's bytes, under its published name
            stimulus = row["stimuli"].split()[0]
            shipped = archive.read(f"demo-bundle/clips/{row['published_name']}")
            assert shipped == f"the clip {stimulus}".encode()
    assert "demo-bundle/analysis/analysis.R" in names


def test_an_experiment_without_responses_yet_is_bundled_without_a_report(tmp_path):
    url = f"sqlite:///{tmp_path / 'data.db'}"
    slug = stored_study(url, "demo", participants=0)  # only the three left out
    made = files(bundle_of(url, slug))
    assert "analysis/analysis.R" not in made and "analysis/report.html" not in made
    assert b"no responses to analyse yet" in made["analysis/NOT-ANALYSED.txt"]
    assert b"The report was not made" in made["README.md"]
