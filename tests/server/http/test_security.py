"""Security: headers, clip paths confined to the clip folder, range requests, Markdown escaped,
a rate limit on session starts, and no participant token in the server's logs.

Servers here are real uvicorn processes (or the app in process where only the app matters), with
`install_security` applied explicitly, so the tests hold whether or not `create_app` calls it.
"""

from __future__ import annotations

import asyncio
import hashlib
import http.client
import subprocess
import sys
import time
import uuid
from pathlib import Path

import httpx
import pytest
from fastapi.testclient import TestClient
from helpers.paths import ROOT
from helpers.servers import LiveServer
from perceptlab.server.config import Settings
from perceptlab.server.http.app import create_app
from perceptlab.server.planning.bots import simulate
from perceptlab.server.store.db import make_engine, make_sessionmaker
from perceptlab.server.trust.limits import take_start

SERVE = """
import sys, uvicorn
from perceptlab.server.http.app import create_app
app = create_app()  # security settings from the PERCEPTLAB_* environment
uvicorn.run(app, host="127.0.0.1", port=int(sys.argv[1]), log_level="info", access_log=True)
"""


class SecureServer(LiveServer):
    """uvicorn at log level info with the access log on, output kept in a file."""

    def __init__(self, database_url: str, experiments: Path, log: Path) -> None:
        super().__init__(database_url, experiments)
        self.log = log

    def start(self) -> None:
        env = {
            **self.env,
            "PERCEPTLAB_EXPERIMENTS_DIR": str(self.experiments),
            "PERCEPTLAB_FRAME_ANCESTORS": '["https://panel.example"]',
            "PERCEPTLAB_RATE_LIMIT_EXEMPT": '["127.0.0.1"]',
        }
        with self.log.open("ab") as out:
            self.process = subprocess.Popen(
                [sys.executable, "-c", SERVE, str(self.port)],
                env=env,
                cwd=ROOT,
                stdout=out,
                stderr=subprocess.STDOUT,
            )
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline:
            try:
                if httpx.get(self.url + "/", timeout=1).status_code == 200:
                    return
            except httpx.HTTPError:
                time.sleep(0.1)
        raise RuntimeError("the server did not start within 30 s:\n" + self.log.read_text())


@pytest.fixture
def secure_server(sqlite_url, experiments_dir, tmp_path):
    server = SecureServer(sqlite_url, experiments_dir, tmp_path / "server.log")
    server.start()
    yield server
    server.stop()


def secured_app(database_url: str, experiments: Path, **security):
    """The app with these security settings."""
    settings = Settings(database_url=database_url, experiments_dir=experiments, **security)
    return create_app(settings)


def raw_get(server: LiveServer, path: str) -> tuple[int, bytes]:
    """A request with the path exactly as written: no client normalises `..` away."""
    connection = http.client.HTTPConnection("127.0.0.1", server.port, timeout=10)
    try:
        connection.putrequest("GET", path, skip_accept_encoding=True)
        connection.endheaders()
        reply = connection.getresponse()
        return reply.status, reply.read()
    finally:
        connection.close()


def demo_clip(experiments_dir: Path) -> tuple[Path, str]:
    """The demo's model-9-1 clip and its published path (the clip's content hash)."""
    clip = experiments_dir.parent / "stimuli" / "clips" / "demo" / "model-9-1.mp4"
    return clip, f"/e/demo/clips/{hashlib.sha256(clip.read_bytes()).hexdigest()[:32]}.mp4"


TRAVERSALS = [
    "/e/demo/clips/../../../../../../etc/passwd",
    "/e/demo/clips/..%2f..%2f..%2f..%2f..%2f..%2fetc%2fpasswd",
    "/e/demo/clips/%2e%2e/%2e%2e/%2e%2e/%2e%2e/%2e%2e/%2e%2e/etc/passwd",
    "/e/demo/clips/%2e%2e%2f%2e%2e%2f%2e%2e%2fexperiments%2fdemo.yaml",
    "/e/demo/clips/../../../experiments/demo.yaml",
    "/e/demo/clips/%2fetc%2fpasswd",
    "/e/demo/clips//etc/passwd",
    "/e/demo/clips/..%5c..%5c..%5cexperiments%5cdemo.yaml",
    "/e/demo/clips/%252e%252e/%252e%252e/experiments/demo.yaml",
    "/e/demo/clips/model-9-1.mp4%00.yaml",
]


@pytest.mark.slow
def test_clip_paths_outside_the_clip_folder_are_refused(secure_server, experiments_dir):
    status, body = raw_get(secure_server, demo_clip(experiments_dir)[1])
    assert status == 200 and len(body) > 1000  # the real clip is served
    for path in TRAVERSALS:
        status, body = raw_get(secure_server, path)
        assert status in (400, 404), (path, status)
        assert b"root:" not in body and b"slug:" not in body, path


@pytest.mark.slow
def test_clips_answer_range_requests_with_206_and_cache_headers(secure_server, experiments_dir):
    clip, path = demo_clip(experiments_dir)
    data = clip.read_bytes()
    url = f"{secure_server.url}{path}"
    whole = httpx.get(url)
    assert whole.status_code == 200 and whole.content == data
    assert whole.headers["accept-ranges"] == "bytes"
    assert "max-age" in whole.headers["cache-control"]
    part = httpx.get(url, headers={"Range": "bytes=100-199"})
    assert part.status_code == 206
    assert part.headers["content-range"] == f"bytes 100-199/{len(data)}"
    assert part.content == data[100:200]
    tail = httpx.get(url, headers={"Range": "bytes=-10"})
    assert tail.status_code == 206 and tail.content == data[-10:]
    beyond = httpx.get(url, headers={"Range": f"bytes={len(data) + 10}-"})
    assert beyond.status_code == 416


def test_security_headers_on_pages_api_static_and_clips(sqlite_url, experiments_dir):
    app = secured_app(sqlite_url, experiments_dir, frame_ancestors=["https://panel.example/"])
    with TestClient(app) as client:
        replies = [
            client.get("/e/demo"),
            client.get("/static/session.js"),
            client.get(demo_clip(experiments_dir)[1]),
            client.post("/api/e/demo/participants", json={"client_id": "headers-test-1"}),
            client.get("/api/participants/" + "x" * 40),  # an error reply carries them too
        ]
    assert [reply.status_code for reply in replies] == [200, 200, 200, 200, 404]
    for reply in replies:
        policy = reply.headers["content-security-policy"]
        assert policy.endswith("frame-ancestors 'self' https://panel.example")
        assert "script-src 'self';" in policy and "media-src 'self' blob:;" in policy
        assert "'unsafe-inline'" not in policy and "'unsafe-eval'" not in policy
        assert reply.headers["x-content-type-options"] == "nosniff"
        assert reply.headers["referrer-policy"] == "no-referrer"


XSS = """slug: xss-test
title: XSS <script>alert('title')</script>
consent: |
  <script>alert('consent')</script> <img src=x onerror="alert(1)">
  [click](javascript:alert(2)) <iframe src="https://evil.example"></iframe>
instructions: "**bold** <b onclick=alert(3)>text</b>"
scale: {type: likert, points: 7}
factors: [{name: smile_type, levels: [posed, spontaneous]}]
stimuli:
  - {id: posed-a, file: posed-a.mp4, levels: {smile_type: posed}}
  - {id: spont-a, file: spont-a.mp4, levels: {smile_type: spontaneous}}
clips: {dir: CLIPS}
"""


def test_html_in_the_designs_markdown_is_shown_as_text(sqlite_url, experiments_dir, tmp_path):
    folder = tmp_path / "xss"
    folder.mkdir()
    clips = experiments_dir / "clips" / "slider-test"
    (folder / "xss-test.yaml").write_text(XSS.replace("CLIPS", str(clips)))
    with TestClient(secured_app(sqlite_url, folder)) as client:
        page = client.get("/e/xss-test").text
    assert "<script>alert" not in page and "<img src=x" not in page and "<iframe" not in page
    assert "onclick=alert" not in page.replace("onclick=alert(3)&gt;", "")
    assert 'href="javascript:' not in page
    assert "&lt;script&gt;alert('consent')&lt;/script&gt;" in page
    assert "XSS &lt;script&gt;alert(&#39;title&#39;)&lt;/script&gt;" in page  # the title too
    assert page.count("<script") == 2  # the config (whose JSON escapes `<`) and main.js
    assert "<strong>bold</strong>" in page  # Markdown itself still renders


@pytest.mark.slow
def test_session_starts_are_rate_limited_per_address(sqlite_url, experiments_dir):
    app = secured_app(
        sqlite_url,
        experiments_dir,
        session_start_burst=3,
        session_starts_per_minute=6,
        rate_limit_exempt=["10.9.9.9"],
    )

    def start(client: TestClient):
        return client.post("/api/e/demo/participants", json={"client_id": uuid.uuid4().hex})

    with TestClient(app, client=("10.0.0.1", 4000)) as one:
        assert [start(one).status_code for _ in range(3)] == [200, 200, 200]
        refused = start(one)
        assert refused.status_code == 429
        assert refused.json()["detail"][0]["type"] == "rate_limited"
        assert 1 <= int(refused.headers["retry-after"]) <= 10
        assert one.get("/e/demo").status_code == 200
        with TestClient(app, client=("10.0.0.2", 4000)) as other:
            assert start(other).status_code == 200  # another address has its own bucket
        with TestClient(app, client=("10.9.9.9", 4000)) as exempt:
            assert all(start(exempt).status_code == 200 for _ in range(5))


def test_the_bucket_refills_at_the_configured_rate(database_url):
    """The bucket lives in the database: every worker and instance on it shares the limit."""
    with make_sessionmaker(make_engine(database_url))() as session:
        assert [take_start(session, "a", 60, 2, now=0.0) for _ in range(2)] == [0.0, 0.0]
        assert take_start(session, "a", 60, 2, now=0.0) == pytest.approx(1.0)
        assert take_start(session, "a", 60, 2, now=0.5) == pytest.approx(0.5)
        assert take_start(session, "a", 60, 2, now=1.01) == 0.0
        assert take_start(session, "b", 60, 2, now=1.01) == 0.0


@pytest.mark.slow
def test_no_participant_token_reaches_the_servers_log(secure_server):
    summary = asyncio.run(simulate(secure_server.url, "demo", 2, 2, seed=3, keep_records=True))
    assert summary["completed"] == 2, summary
    tokens = {record["token"] for record in summary["records"]}
    for token in tokens:
        assert httpx.get(f"{secure_server.url}/api/participants/{token}").status_code == 200
    assert httpx.get(f"{secure_server.url}/api/participants/{'y' * 43}").status_code == 404
    secure_server.stop()
    log = secure_server.log.read_text()
    assert log.count("/responses HTTP/1.1") >= 40, log[-2000:]  # the access log was on
    for token in [*tokens, "y" * 43]:
        assert token not in log
    assert "/api/participants/…/responses" in log


CHROMIUM = Path("/usr/bin/chromium")


@pytest.mark.slow
def test_the_policy_lets_a_session_run_in_chromium(secure_server):
    """The CSP blocks nothing the pages need: consent, a clip from a blob: URL, an answer."""
    if not CHROMIUM.exists():
        pytest.skip("Debian's chromium is not installed at /usr/bin/chromium")
    from helpers.browser import FLAGS, rate_likert, wait_screen
    from playwright.sync_api import sync_playwright

    with sync_playwright() as playwright:
        browser = playwright.chromium.launch(executable_path=str(CHROMIUM), args=FLAGS)
        page = browser.new_context().new_page()
        page.add_init_script(
            "window.__violations = [];"
            "document.addEventListener('securitypolicyviolation',"
            " (e) => window.__violations.push(e.violatedDirective + ' ' + e.blockedURI));"
        )
        reply = page.goto(f"{secure_server.url}/e/demo")
        assert "frame-ancestors" in reply.headers["content-security-policy"]
        wait_screen(page, "consent")
        page.keyboard.press("Enter")
        wait_screen(page, "instructions")
        page.keyboard.press("Enter")
        rate_likert(page, 0, 4)
        page.wait_for_selector("body[data-outbox='0']")
        violations = page.evaluate("window.__violations")
        browser.close()
    assert violations == []
