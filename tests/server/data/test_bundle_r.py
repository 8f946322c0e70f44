"""The bundle's analysis.R, run by Rscript, prints every number of perceptlab's report.

For the demo and simulated data of the thesis designs (the pooled error of
smile-linearity-head, the trial-level mixed model of smile-model-characters, the multivariate
ANOVA of blink-profiles, the staircases of blink-duration-2afc), the bundle is written
(`server/data/bundle.py`), its `analysis/analysis.R` run with Rscript, and each number of
`analysis/numbers.tsv` (perceptlab's report) compared with the line R printed for it, at the
tolerances of the analysis tests against the same R functions (`bundle_numbers.TOLERANCES`:
1e-6 relative; 1e-4 for the mixed model, as test_mixed_model.py; 5e-3 for Tukey's p at few
df, as test_posthoc.py). Skipped, saying why, where R or one of its packages is missing.
"""

from __future__ import annotations

import csv
import io
import shutil
import subprocess

import pytest
from helpers.bundles import bundle_of, stored_study
from helpers.paths import EXPERIMENTS
from helpers.psychds import psychds_problems
from perceptlab.server.data.bundle import write_bundle
from perceptlab.server.data.bundle_numbers import parse_r_output, tolerance

pytestmark = pytest.mark.slow  # R starts afex and lme4 for each design: 5-25 s apiece

PACKAGES = ("afex", "emmeans", "car", "lmerTest", "pbkrtest")


def r_missing() -> str | None:
    """Why analysis.R cannot run here, or None."""
    if shutil.which("Rscript") is None:
        return "Rscript is not installed (Debian: apt-get install r-base-core)"
    probe = "for (p in commandArgs(TRUE)) if (!nzchar(system.file(package = p))) cat(p, '')"
    done = subprocess.run(
        ["Rscript", "-e", probe, *PACKAGES], capture_output=True, text=True, check=False
    )
    missing = done.stdout.split()
    if done.returncode != 0 or missing:
        names = " ".join(f"r-cran-{name.lower()}" for name in missing) or done.stderr[-200:]
        return f"R packages missing (Debian: apt-get install {names})"
    return None


@pytest.fixture(scope="module")
def r_ready():
    reason = r_missing()
    if reason:
        pytest.skip(reason)


def perceptlab_numbers(path) -> dict[str, float | None]:
    lines = path.read_text().splitlines()[1:]
    return {
        key: None if value == "NA" else float(value)
        for key, value in (line.split("\t") for line in lines)
    }


# (design, simulated participants): enough for every test to be defined, few enough to be quick
DESIGNS = [
    ("demo", 10),
    ("smile-linearity-head", 12),  # pooled error, Tukey simple effects
    ("smile-model-characters", 24),  # mixed model, 8 participants per character
    # multivariate post hocs of 5 profiles x 4 durations: 12 within df of the interaction need
    # 13 participants for its multivariate tests
    ("blink-profiles", 14),
    ("blink-duration-2afc", 6),  # staircases: order bias, psychometric fits
    ("blink-profiles-2afc", 8),  # fixed pairs: binomial tests, Holm over the pairs
]


@pytest.mark.parametrize(("name", "participants"), DESIGNS)
def test_analysis_r_prints_every_number_of_the_report(name, participants, tmp_path, r_ready):
    compared(name, participants, tmp_path)


def test_a_kenward_roger_mixed_model_is_reproduced_with_pbkrtest(tmp_path, r_ready):
    # smile-model-characters with `ddf: kenward-roger` (its stimulus CSV beside it)
    text = (EXPERIMENTS / "smile-model-characters.yaml").read_text()
    assert "  random: [participant]\n" in text
    text = text.replace(
        "  random: [participant]\n", "  random: [participant]\n  ddf: kenward-roger\n"
    )
    (tmp_path / "smile-model-characters.yaml").write_text(text)
    shutil.copy(EXPERIMENTS / "smile-model-characters.csv", tmp_path)
    bundle = compared(tmp_path / "smile-model-characters.yaml", 12, tmp_path)
    assert bundle.declared.call["ddf"] == "kenward-roger"


def compared(name, participants: int, tmp_path):
    """Write the bundle of simulated data of design `name`, run its analysis.R, compare."""
    url = f"sqlite:///{tmp_path / 'data.db'}"
    slug = stored_study(url, name, participants=participants)
    bundle = bundle_of(url, slug)
    out = write_bundle(bundle, tmp_path / "bundle")
    assert psychds_problems(out) == []
    # run from another folder: the script finds the bundle from its own path
    done = subprocess.run(
        ["Rscript", str(out / "analysis" / "analysis.R")],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        check=False,
    )
    assert done.returncode == 0, done.stderr[-3000:]
    printed = parse_r_output(done.stdout)
    mine = perceptlab_numbers(out / "analysis" / "numbers.tsv")
    mixed = bundle.declared is not None and bundle.declared.call.get("model") == "mixed"
    assert len(mine) > 40  # every table of the report is in it
    assert sorted(set(mine) - set(printed)) == []  # R prints each number of the report
    differ = []
    for key, value in mine.items():
        theirs = printed[key]
        if value is None or theirs is None:  # shown as "-" by the report: R's NA
            if (value, theirs) != (None, None):
                differ.append((key, value, theirs))
            continue
        rel, absolute = tolerance(key, mixed)
        if abs(value - theirs) > max(rel * abs(theirs), absolute):
            differ.append((key, value, theirs))
    assert differ == []
    assert "VERSION\tR\t" in done.stdout
    # the design's rules, applied again by R to the data, leave out whom the report left out
    text = (out / "analysis" / "exclusions.csv").read_text()
    listed = [tuple(row) for row in csv.reader(io.StringIO(text))][1:]
    lines = done.stdout.splitlines()
    again = [tuple(line.split("\t")[1:]) for line in lines if line.startswith("EXCLUDED\t")]
    assert again == listed
    assert len(listed) == 3 and "exclude others" not in done.stderr
    return bundle
