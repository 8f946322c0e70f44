"""`perceptlab analyze --data FILE --model mixed` end to end, as a researcher runs it (a new
process, the real CSV), against lmerTest and emmeans (tests/r/make_mixed_fixtures.R,
tests/r/make_contrast_fixtures.R)."""

import json
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest
from helpers.paths import ROOT

pytestmark = pytest.mark.slow  # each test runs `perceptlab analyze` in a subprocess

FIXTURES = ROOT / "tests" / "fixtures" / "analysis"
MIXED = json.loads((FIXTURES / "mixed.json").read_text())
CONTRASTS = json.loads((FIXTURES / "contrasts.json").read_text())
# the "crossed" case of make_mixed_fixtures.R:
# lmer(response ~ smile * head + (1 | participant) + (1 | stimulus)), 5 % of trials missing
ARGV = [
    "analyze",
    "--data",
    str(FIXTURES / "smile61_holes.csv"),
    "--within",
    "smile,head",
    "--model",
    "mixed",
    "--random",
    "participant,stimulus",
    "--posthoc",
    "smile",
    "--adjust",
    "tukey",
    "--contrast",
    "smile=model vs ease:-1,1,0,0; posed vs spont:0,0,1,-1",
    "--contrast-adjust",
    "bonferroni",
]


def perceptlab(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "perceptlab", *args],
        cwd=ROOT,
        capture_output=True,
        text=True,
        check=False,
        timeout=600,
    )


@pytest.fixture(scope="module")
def json_run():
    out = perceptlab(*ARGV, "--format", "json")
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout)


def canonical(name: str) -> str:
    return ":".join(sorted(name.split(":")))


def test_mixed_json_gives_lmertests_satterthwaite_tests(json_run):
    # expected: anova(lmer(...), type = 3, ddf = "Satterthwaite") (mixed.json "crossed");
    # an optimiser is involved, hence 1e-4
    ref = {canonical(r["effect"]): r for r in MIXED["crossed"]["anova"]}
    rows = {canonical(r["effect"]): r for r in json_run["anova"]}
    assert set(rows) == set(ref)
    for effect, row in rows.items():
        assert row["df1"] == ref[effect]["df1"]
        for key in ("df2", "F", "p"):
            assert row[key] == pytest.approx(ref[effect][key], rel=1e-4), (effect, key)
        # a mixed model has no sums of squares, epsilons or generalized eta squared
        assert row["mse"] is None and row["ges"] is None and row["eps_gg"] is None
    meta = json_run["meta"]
    assert (meta["model"], meta["random"]) == ("mixed", ["participant", "stimulus"])
    assert meta["n_trials"] == MIXED["crossed"]["n"]  # nrow(holes)
    assert meta["n_participants"] == 61
    assert json_run["sphericity"] == [] and json_run["multivariate"] == []
    # every participant is in the model, even those missing a cell
    assert json_run["excluded"] == []
    variance = pd.DataFrame(meta["variance"])
    ref_var = pd.DataFrame(MIXED["crossed"]["variance"])  # as.data.frame(VarCorr(fit))
    np.testing.assert_allclose(variance.vcov, ref_var.vcov, rtol=1e-4)


def test_mixed_json_posthocs_and_contrasts_are_emmeans(json_run):
    # pairs(emmeans(fit, ~smile)) with Tukey, lmer.df = "satterthwaite" (mixed.json)
    ref = [r for r in MIXED["crossed"]["posthoc"] if r["spec"] == "smile"]
    got = {r["contrast"]: r for r in json_run["posthoc"]}
    assert len(got) == len(ref) == 6
    for r in ref:
        mine = got[r["contrast"]]
        assert (mine["model"], mine["adjust"]) == ("mixed", "tukey")
        for key in ("se", "df", "p_adj"):
            assert mine[key] == pytest.approx(r[key], rel=1e-4), key
    # contrast(emmeans(mixed_fit, ~smile), method = list(...), adjust = "bonferroni")
    case = next(
        c
        for c in CONTRASTS["cases"]
        if c["design"] == "smile61_holes" and c["spec"] == ARGV[-3] and c["model"] == "mixed"
    )
    got = {r["contrast"]: r for r in json_run["contrasts"]}
    for r in case["rows"]:
        mine = got[r["contrast"]]
        assert mine["estimate"] == pytest.approx(r["estimate"], rel=1e-6)
        for key in ("se", "df", "p_adj", "ci_low"):
            assert mine[key] == pytest.approx(r[key], rel=1e-4), key
    assert json_run["meta"]["contrast_adjust"] == "bonferroni"


def test_mixed_text_header_says_what_the_model_used():
    out = perceptlab(*ARGV)
    assert out.returncode == 0, out.stderr
    text = out.stdout
    header = text.splitlines()[0]
    assert header.startswith("Linear mixed model of response, 61 participants, ")
    n = MIXED["crossed"]["n"]
    assert (
        f"{n} trials (one row per trial, none averaged; random intercepts: participant, stimulus)"
        in (header)
    )
    assert "averaged per participant" not in text
    assert "η²G" not in text  # the mixed model's F tests carry no η²G (it was "n/a")
    assert "smile: F(3, " in text and "(mixed model, Satterthwaite df)" in text
    assert "Type 3 F tests (Satterthwaite denominator df)" in text
    assert "Mauchly" not in text
    assert "Planned contrasts (estimated marginal means; linear mixed model" in text
    assert "model vs ease: ψ = " in text
    # the descriptives cannot use participants missing a cell; the report says so
    assert "the descriptives use the" in text


def test_contrast_flag_errors_are_one_line():
    out = perceptlab(
        "analyze",
        "--data",
        str(FIXTURES / "smile61.csv"),
        "--within",
        "smile,head",
        "--contrast",
        "smile=a:1,-1",
    )
    assert out.returncode == 2
    assert "give 4 weights, one per level in this order: ease, model, posed, spontaneous" in (
        out.stderr
    )
    assert "Traceback" not in out.stderr


def test_kenward_roger_through_the_cli():
    # expected: KRmodcomp(fit, L) per term (kenward_roger.json "crossed", make_kr_fixtures.R)
    ref = json.loads((FIXTURES / "kenward_roger.json").read_text())["crossed"]
    out = perceptlab(*ARGV[:9], "--ddf", "kenward-roger", "--format", "json")
    assert out.returncode == 0, out.stderr
    res = json.loads(out.stdout)
    rows = {canonical(r["effect"]): r for r in res["anova"]}
    for r in ref["kr"]:
        mine = rows[canonical(r["effect"])]
        assert mine["df2"] == pytest.approx(r["df2"], rel=1e-4)
        assert mine["F"] == pytest.approx(r["F"], rel=1e-4)
    assert res["meta"]["ddf"] == "kenward-roger"
    text = perceptlab(*ARGV[:9], "--ddf", "kenward-roger").stdout
    assert "(mixed model, Kenward-Roger df)" in text and "Satterthwaite" not in text
    # Kenward-Roger df belong to the mixed model: one line, exit code 2, elsewhere
    out = perceptlab(*ARGV[:5], "--ddf", "kenward-roger")
    assert out.returncode == 2 and "a choice of the mixed model" in out.stderr


def test_mixed_html_report_says_what_the_model_used():
    out = perceptlab(*ARGV, "--format", "html")
    assert out.returncode == 0, out.stderr
    page = out.stdout
    assert "<h2>Linear mixed model</h2>" in page and "<h2>Random effects</h2>" in page
    assert "one row per trial, none averaged" in page
    assert "Trials were averaged" not in page and "Mauchly" not in page
    assert "η²G" not in page.split("<h2>Results</h2>")[1].split("</ul>")[0]
    assert "<h2>Planned contrasts</h2>" in page and "model vs ease" in page
