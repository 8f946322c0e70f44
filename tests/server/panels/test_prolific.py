"""`perceptlab prolific ...` against a loopback service that keeps Prolific's documented
contract (tests/prolific_fake.py): draft, publish, submissions, review, bonuses, errors."""

from __future__ import annotations

import json
import math
import os
import shutil
import subprocess
import sys
import uuid

import pytest
from helpers.paths import ROOT
from helpers.prolific_fake import TOKEN, FakeProlific
from helpers.taking_part import backdate
from imageio_ffmpeg import count_frames_and_secs
from perceptlab.server.cli import main
from perceptlab.server.config import Settings, get_settings
from perceptlab.server.design.loading import load_design
from perceptlab.server.panels import prolific_plan as plan
from perceptlab.server.panels.prolific import Prolific, ProlificError

URL = "https://lab.example"
PARAMS = "PROLIFIC_PID={{%PROLIFIC_PID%}}&STUDY_ID={{%STUDY_ID%}}&SESSION_ID={{%SESSION_ID%}}"


@pytest.fixture(scope="module")
def service():
    fake = FakeProlific().start()
    yield fake
    fake.stop()


@pytest.fixture
def fake(service, monkeypatch):
    service.reset()
    monkeypatch.setenv("PROLIFIC_API_TOKEN", TOKEN)
    monkeypatch.setenv("PROLIFIC_API_URL", service.url)
    yield service
    get_settings.cache_clear()


def run(capsys, *args: str) -> tuple[int, str, str]:
    code = main(["prolific", *args])
    out, err = capsys.readouterr()
    return code, out, err


def test_create_sends_the_documented_draft_and_publish_opens_it(fake, capsys, experiments_dir):
    design_file = experiments_dir / "prolific-test.yaml"
    code, out, err = run(capsys, "create", str(design_file), "--url", URL, "--reward", "1.50")
    assert code == 0, err
    [study] = fake.state.studies.values()
    # The expected minutes from the clip files themselves (ffmpeg's count of frames and
    # seconds), not from the manifest the command reads: 2 min + 3 x (clip + 4 s), rounded up.
    clips = experiments_dir / "clips" / "prolific-test"
    seconds = sum(count_frames_and_secs(str(clips / f"s-{p}.mp4"))[1] for p in PROFILES)
    minutes = math.ceil((120 + seconds + 3 * 4) / 60)
    assert study == {
        "id": study["id"],
        "status": "UNPUBLISHED",
        "places_taken": 0,
        "name": "Panel test (prolific)",
        "internal_name": "prolific-test",
        "description": "Rate three short clips.",
        "external_study_url": f"{URL}/e/prolific-test?{PARAMS}",
        "prolific_id_option": "url_parameters",
        "completion_codes": [
            {
                "code": "C0MPL3TE",
                "code_type": "COMPLETED",
                "actions": [{"action": "MANUALLY_REVIEW"}],
            }
        ],
        "total_available_places": 1,  # the design's target_participants
        "estimated_completion_time": minutes,
        "reward": 150,  # cents
        "device_compatibility": ["desktop"],
        "filters": [],
    }
    assert f"estimated time: {minutes} min = 2 min" in out and "3 trials" in out
    assert f"draft study {study['id']} created (UNPUBLISHED)" in out

    code, out, err = run(capsys, "publish", study["id"])
    assert code == 0, err
    assert out.strip() == f"study {study['id']}: ACTIVE"
    assert fake.state.studies[study["id"]]["status"] == "ACTIVE"
    # Publishing twice is Prolific's 400, told as such (no traceback).
    code, out, err = run(capsys, "publish", study["id"])
    assert code == 1
    assert err.strip() == (
        f"perceptlab: Prolific answered 400 to POST /api/v1/studies/{study['id']}/transition/: "
        "Bad request - a study that is ACTIVE cannot be published"
    )


PROFILES = ("model", "linear", "ease")


def test_a_dry_run_create_prints_the_request_and_sends_nothing(fake, capsys, experiments_dir):
    design_file = experiments_dir / "prolific-test.yaml"
    args = ["--url", URL, "--reward", "2", "--minutes", "7", "--devices", "desktop,tablet"]
    code, out, err = run(capsys, "create", str(design_file), *args, "--dry-run")
    assert code == 0, err
    assert fake.state.requests == []
    printed = json.loads(out[out.index("{") : out.rindex("}") + 1])
    assert printed["estimated_completion_time"] == 7 and printed["reward"] == 200
    assert printed["device_compatibility"] == ["desktop", "tablet"]
    assert "reward: 200 cents, 17.14 per hour" in out  # 2.00 x 60 / 7
    code, _, err = run(capsys, "create", str(design_file), *args)
    assert code == 0, err
    [study] = fake.state.studies.values()
    assert {key: study[key] for key in printed} == printed  # what was printed is what is sent


def test_create_refuses_designs_prolific_cannot_run(fake, capsys, experiments_dir, tmp_path):
    text = (experiments_dir / "prolific-test.yaml").read_text()
    no_code = tmp_path / "no-code.yaml"
    no_code.write_text(text.replace("completion_code: C0MPL3TE\n", ""))
    code, _, err = run(
        capsys, "create", str(no_code), "--url", URL, "--reward", "1", "--minutes", "5"
    )
    assert code == 1 and "has no completion_code: Prolific needs the code in advance" in err
    link = tmp_path / "link.yaml"
    link.write_text(text.replace("recruitment: prolific", "recruitment: link"))
    code, _, err = run(capsys, "create", str(link), "--url", URL, "--reward", "1", "--minutes", "5")
    assert code == 1 and "has recruitment 'link': set `recruitment: prolific`" in err
    good = experiments_dir / "prolific-test.yaml"
    for bad, says in [
        (["--reward", "1.505"], "--reward: '1.505' must be positive with at most two decimals"),
        (["--reward", "two"], "--reward: 'two' is not an amount"),
        (["--reward", "1", "--devices", "phone"], "--devices: phone is not one of"),
        (["--reward", "1", "--url", "lab.example"], "--url must start with https://"),
    ]:
        code, _, err = run(capsys, "create", str(good), "--url", URL, "--minutes", "5", *bad)
        assert code == 1 and says in err, err
    assert fake.state.requests == []


def test_clip_durations_come_from_the_files_when_there_is_no_manifest(experiments_dir, tmp_path):
    clips = experiments_dir / "clips" / "prolific-test"
    copied = tmp_path / "clips" / "prolific-test"
    copied.mkdir(parents=True)
    shutil.copy(experiments_dir / "prolific-test.yaml", tmp_path)
    for profile in PROFILES:
        shutil.copy(clips / f"s-{profile}.mp4", copied)
    loaded = load_design(tmp_path / "prolific-test.yaml")
    files = {f"s-{p}.mp4" for p in PROFILES}
    from_files = plan.clip_seconds(loaded.clip_dir, files)
    from_manifest = plan.clip_seconds(clips, files)
    assert not (loaded.clip_dir / "manifest.csv").exists()
    for file in files:  # ffmpeg's duration and frames / fps agree to within a frame at 30 fps
        assert from_files[file] == pytest.approx(from_manifest[file], abs=1 / 30)
    (loaded.clip_dir / "s-ease.mp4").unlink()
    with pytest.raises(ValueError, match=r"s-ease.mp4 not in .*or give --minutes"):
        plan.estimate_minutes(loaded)


@pytest.mark.slow
def test_a_missing_or_refused_token_is_a_clear_error(fake, capsys, monkeypatch):
    env = {key: value for key, value in os.environ.items() if not key.startswith("PROLIFIC_")}
    command = [sys.executable, "-m", "perceptlab", "prolific", "submissions", "abc123"]
    unset = subprocess.run(command, env=env, cwd=ROOT, capture_output=True, text=True, check=False)
    assert unset.returncode == 1 and "Traceback" not in unset.stderr
    assert unset.stderr.startswith("perceptlab: PROLIFIC_API_TOKEN is not set: create an API token")
    monkeypatch.setenv("PROLIFIC_API_TOKEN", "not-the-token")
    code, _, err = run(capsys, "submissions", "abc123")
    assert code == 1
    assert err.strip() == (
        "perceptlab: Prolific refused the token (401): Unauthorized - Invalid token. Check "
        "PROLIFIC_API_TOKEN: a token can be deleted, or belong to another workspace"
    )


def test_the_api_s_4xx_answers_are_told_with_their_details(fake):
    with Prolific(TOKEN, fake.url) as api:
        with pytest.raises(ProlificError) as refused:
            api.create_study({"name": "x", "colour": "red"})
        with pytest.raises(ProlificError, match=r"answered 404 to GET /api/v1/studies/ab12/"):
            api.submissions("ab12")
        with pytest.raises(ProlificError, match="is not a Prolific id"):
            api.publish("../users/me")  # an id never becomes another path
    said = str(refused.value)
    assert said.startswith("Prolific answered 400 to POST /api/v1/studies/: Bad request - ")
    assert "colour: Unknown field." in said
    assert "completion_codes: This field is required." in said
    with pytest.raises(ProlificError, match="cannot reach Prolific at http://127.0.0.1:9"):
        Prolific(TOKEN, "http://127.0.0.1:9").study("ab12")


def test_submissions_reads_every_page_and_a_throttled_call_is_sent_again(fake, capsys):
    study = new_study(fake)
    fake.state.page_size = 2
    made = [fake.state.add_submission(study, f"p{n}", study_code="C0MPL3TE") for n in range(5)]
    fake.state.throttle = 2  # two 429s with Retry-After: 0, then the answers
    code, out, err = run(capsys, "submissions", study)
    assert code == 0, err
    lines = out.strip().splitlines()
    assert lines[-1] == "5 submission(s)"
    assert [line.split()[0] for line in lines[:-1]] == [s["id"] for s in made]
    assert [request[0] for request in fake.state.requests] == ["GET"] * 5  # 2 refused + 3 pages
    code, out, _ = run(capsys, "submissions", study, "--format", "json")
    assert [item["participant_id"] for item in json.loads(out)] == [f"p{n}" for n in range(5)]


def new_study(fake) -> str:
    study = {"id": uuid.uuid4().hex[:24], "status": "ACTIVE"}
    fake.state.studies[study["id"]] = study
    return study["id"]


@pytest.fixture
def app_client(database_url, experiments_dir, monkeypatch):
    """The server's API on each kind of database, which `perceptlab prolific review` reads."""
    from fastapi.testclient import TestClient
    from perceptlab.server.http.app import create_app

    monkeypatch.setenv("DATABASE_URL", database_url)
    get_settings.cache_clear()
    settings = Settings(database_url=database_url, experiments_dir=experiments_dir)
    with TestClient(create_app(settings)) as test_client:
        yield test_client


def take_part(client, panel: dict, *, played: bool = True, finish: bool = True) -> None:
    start = client.post(
        "/api/e/prolific-test/participants", json={"client_id": uuid.uuid4().hex, "panel": panel}
    ).json()
    for trial in start["trials"] if finish else start["trials"][:1]:
        body = {
            "trial_index": trial["index"],
            "value": 3 + trial["index"],
            "rt_ms": 900,
            "plays": 1,
            "idempotency_key": uuid.uuid4().hex,
        }
        if played:
            body["rating_enabled_at"] = "2026-12-14T10:00:00Z"
        reply = client.post(f"/api/participants/{start['token']}/responses", json=body)
        assert reply.status_code == 200, reply.text
    if finish:
        backdate(client, start, minutes=1)  # as long as a participant takes to play the clips
        assert client.post(f"/api/participants/{start['token']}/complete").is_success


@pytest.mark.slow
def test_review_is_a_dry_run_until_apply_then_approves_rejects_and_returns(
    fake, capsys, app_client
):
    study = new_study(fake)
    fake.state.page_size = 2  # the review reads every page too
    add = fake.state.add_submission
    kept, unplayed, unfinished = (
        add(study, "00000000000000000000ce01"),
        add(study, "00000000000000000000ce02"),
        add(study, "00000000000000000000ce03"),
    )
    nobody = add(
        study, "00000000000000000000ce04"
    )  # took the study on Prolific, never reached the server
    active = add(study, "00000000000000000000ce05", status="ACTIVE", completed_at=None)
    done = add(study, "00000000000000000000ce06", status="APPROVED")
    take_part(
        app_client,
        {"PROLIFIC_PID": "00000000000000000000ce01", "STUDY_ID": study, "SESSION_ID": kept["id"]},
    )
    take_part(
        app_client, {"PROLIFIC_PID": "00000000000000000000ce02", "STUDY_ID": study}, played=False
    )
    take_part(
        app_client, {"PROLIFIC_PID": "00000000000000000000ce03", "STUDY_ID": study}, finish=False
    )
    take_part(app_client, {"PROLIFIC_PID": "00000000000000000000ce05", "STUDY_ID": study})
    # the same Prolific id in an earlier Prolific study is not this submission's session
    take_part(
        app_client, {"PROLIFIC_PID": "00000000000000000000ce04", "STUDY_ID": "an-older-study"}
    )
    take_part(app_client, {"PROLIFIC_PID": "00000000000000000000ce06", "STUDY_ID": study})

    code, out, err = run(capsys, "review", "prolific-test", study)
    assert code == 0, err
    assert fake.state.mutations() == []  # nothing was changed
    assert {s["status"] for s in (kept, unplayed, unfinished, nobody)} == {"AWAITING REVIEW"}
    lines = {line.split()[1]: line for line in out.splitlines()[:-1]}
    assert lines[kept["id"]].startswith("approve ") and "completed, kept" in lines[kept["id"]]
    assert lines[unplayed["id"]].startswith("reject ")
    assert lines[unplayed["id"]].endswith(
        ": rated a clip that had not played to its end [FAILED_INSTRUCTIONS]"
    )
    assert lines[unfinished["id"]].startswith("return ")
    assert lines[unfinished["id"]].endswith(": the session was not completed")
    assert (
        lines[nobody["id"]].startswith("return ")
        and "  participant -: no session" in lines[nobody["id"]]
    )
    assert lines[active["id"]].startswith("leave ") and lines[active["id"]].endswith(
        ": ACTIVE on Prolific"
    )
    assert lines[done["id"]].endswith(": APPROVED on Prolific")
    assert out.splitlines()[-1] == (
        "dry run (1 approve, 1 reject, 2 return, 2 leave): nothing was changed; --apply does it"
    )

    code, out, err = run(capsys, "review", "prolific-test", study, "--apply")
    assert code == 0, err
    assert out.splitlines()[-1] == "done: 1 approve, 1 reject, 2 return, 2 leave"
    posted = [(path, body) for method, path, body in fake.state.mutations()]
    assert posted[0] == ("/api/v1/submissions/bulk-approve/", {"submission_ids": [kept["id"]]})
    assert kept["status"] == "APPROVED" and unplayed["status"] == "REJECTED"
    assert unplayed["review"]["rejection_category"] == "FAILED_INSTRUCTIONS"
    message = unplayed["review"]["message"]
    assert len(message) >= 100 and "(rated a clip that had not played to its end)" in message
    assert unfinished["return_reasons"] == ["the session was not completed"]
    assert nobody["return_reasons"] == ["no session with this Prolific ID reached the experiment"]
    assert active["status"] == "ACTIVE" and active["return_requested"] is None
    assert len(posted) == 4  # one bulk approval, one rejection, two return requests

    # Run again: everything is decided already, so nothing more is sent.
    code, out, _ = run(capsys, "review", "prolific-test", study, "--apply")
    assert out.splitlines()[-1] == "done: 0 approve, 0 reject, 0 return, 6 leave"
    assert len(fake.state.mutations()) == 4


@pytest.mark.slow
def test_review_can_ask_the_excluded_to_return_instead(fake, capsys, app_client):
    study = new_study(fake)
    unplayed = fake.state.add_submission(study, "00000000000000000000ce07")
    take_part(
        app_client, {"PROLIFIC_PID": "00000000000000000000ce07", "STUDY_ID": study}, played=False
    )
    code, out, err = run(
        capsys, "review", "prolific-test", study, "--excluded", "return", "--apply"
    )
    assert code == 0, err
    assert unplayed["status"] == "AWAITING REVIEW"
    assert unplayed["return_reasons"] == ["rated a clip that had not played to its end"]


@pytest.mark.slow
def test_review_of_an_unknown_experiment_is_an_error(fake, capsys, app_client):
    code, _, err = run(capsys, "review", "no-such-study", new_study(fake))
    assert code == 1 and "no experiment 'no-such-study'" in err


def test_bonuses_are_set_up_then_paid_once_and_only_with_apply(fake, capsys, tmp_path):
    study = new_study(fake)
    for pid in ("pa", "pb"):
        fake.state.add_submission(study, pid, status="APPROVED")
    fake.state.add_submission(study, "pc")  # awaiting review: no flat bonus
    sheet = tmp_path / "bonuses.csv"
    sheet.write_text("participant_id,amount\npa,0.50\npb,1.25\n")

    code, out, err = run(capsys, "bonus", study, "--csv", str(sheet))
    assert code == 0, err
    assert out.splitlines() == [
        "bonus pa 0.50",
        "bonus pb 1.25",
        "dry run (2 bonuses, 1.75 before fees): nothing was paid",
    ]
    assert fake.state.mutations() == [] and fake.state.payments == []

    code, out, err = run(capsys, "bonus", study, "--csv", str(sheet), "--apply")
    assert code == 0, err
    setup, pay = fake.state.mutations()
    assert setup == (
        "POST",
        "/api/v1/submissions/bonus-payments/",
        {"study_id": study, "csv_bonuses": "pa,0.50\npb,1.25"},
    )
    [bulk] = fake.state.bulk_bonuses.values()
    assert pay == ("POST", f"/api/v1/bulk-bonus-payments/{bulk['id']}/pay/", {})
    assert fake.state.payments == [{"bulk": bulk["id"], "rows": bulk["rows"]}]
    assert f"set up {bulk['id']}: amount 175.0, fees 58.34, vat 0.0, total 233.34 (cents)" in out

    fake.reset()
    study = new_study(fake)
    for pid, status in (("pa", "APPROVED"), ("pb", "APPROVED"), ("pc", "AWAITING REVIEW")):
        fake.state.add_submission(study, pid, status=status)
    code, out, err = run(capsys, "bonus", study, "--amount", "0.40", "--apply")
    assert code == 0, err
    assert fake.state.mutations()[0][2]["csv_bonuses"] == "pa,0.40\npb,0.40"
    assert len(fake.state.payments) == 1


def test_bad_bonus_lists_are_refused_before_anything_is_sent(fake, capsys, tmp_path):
    study = new_study(fake)
    fake.state.add_submission(study, "pa", status="APPROVED")
    sheet = tmp_path / "bonuses.csv"
    for text, says in [
        ("pa,0.50\nstranger,1.00\n", f"not in study {study}: stranger"),
        ("pa,1.234\n", "bonus CSV line 1: '1.234' must be positive with at most two decimals"),
        ("pa,0.50\npa,0.20\n", "bonus CSV line 2: pa appears twice"),
        ("pa;0.50\n", "bonus CSV line 1: expected participant_id,amount"),
        ("participant_id,amount\n", "the bonus CSV has no participant_id,amount lines"),
    ]:
        sheet.write_text(text)
        code, _, err = run(capsys, "bonus", study, "--csv", str(sheet), "--apply")
        assert code == 1 and says in err, err
    code, _, err = run(capsys, "bonus", study, "--csv", str(tmp_path / "none.csv"))
    assert code == 1 and "none.csv" in err
    assert fake.state.mutations() == []


def test_exclusion_reasons_map_to_prolific_rejection_categories():
    # The reasons as study.exclusions writes them (tests/server/review/test_exclusions.py checks
    # that text).
    assert plan.rejection_category("failed 2 catch trial(s); median rt 90 ms is below 200 ms") == (
        "FAILED_CHECK"
    )
    assert plan.rejection_category("median rt 90 ms is below 200 ms") == "TOO_QUICKLY"
    assert plan.rejection_category("the same rating on every trial") == "LOW_EFFORT"
    assert plan.rejection_category("same device as participant 3") == "OTHER"
    assert len(plan.rejection_message("x")) >= 100


def test_an_adaptive_designs_minutes_count_every_trial_its_procedures_may_give(tmp_path):
    from perceptlab.server.design.adaptive import grid_clips

    shutil.copy(ROOT / "tests" / "adaptive" / "blink-2afc-test.yaml", tmp_path)
    loaded = load_design(tmp_path / "blink-2afc-test.yaml", check_files=False)
    loaded.clip_dir.mkdir(parents=True)
    rows = [f"{clip.file},36,30" for clip in grid_clips(loaded.design)]  # 1.2 s each
    (loaded.clip_dir / "manifest.csv").write_text("file,frames,fps\n" + "\n".join(rows) + "\n")
    estimate = plan.estimate_minutes(loaded)
    # two staircases stopping after 5 trials each: 10 trials of two 1.2 s clips and 4 s to
    # answer, after 2 min: 120 + 10 x (2.4 + 4) = 184 s, 4 min rounded up
    assert estimate.minutes == 4
    assert "+ 10 trials x (clip 2.4 s on average + 4 s" in estimate.how
