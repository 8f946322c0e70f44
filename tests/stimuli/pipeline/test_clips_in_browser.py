"""Built clips, padded to one size, play in Debian's Chromium (headless): H.264 MP4 and VP9
WebM."""

from __future__ import annotations

import functools
import http.server
import threading

import pytest
from perceptlab.stimuli.pipeline.build import ClipSpec, build_clips

PLAY = """async (src) => {
  const v = document.createElement('video');
  v.muted = true; v.src = src; document.body.appendChild(v);
  await new Promise((ok, bad) => { v.onloadeddata = ok; v.onerror = () => bad(v.error.code); });
  await v.play();
  await new Promise((ok) => { v.onended = ok; });
  return {w: v.videoWidth, h: v.videoHeight, duration: v.duration,
          frames: v.getVideoPlaybackQuality().totalVideoFrames};
}"""


@pytest.fixture(scope="module")
def served(tmp_path_factory: pytest.TempPathFactory, browser):
    out = tmp_path_factory.mktemp("clips")
    build_clips(
        [
            ClipSpec(
                "mp4", "blink.mp4", {}, {"model": "blink", "profile": "model", "duration_frames": 9}
            ),
            ClipSpec("webm", "smile.webm", {}, {"model": "smile", "smile_type": "model"}),
        ],
        out,
        progress=False,
    )
    handler = functools.partial(http.server.SimpleHTTPRequestHandler, directory=str(out))
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler)
    threading.Thread(target=server.serve_forever, daemon=True).start()
    page = browser.new_page()  # Debian's Chromium, from conftest
    page.goto(f"http://127.0.0.1:{server.server_port}/")
    yield page, out
    page.close()
    server.shutdown()


@pytest.mark.parametrize("name", ["blink.mp4", "smile.webm"])
def test_clip_plays_to_the_end_in_chromium(served, name: str) -> None:
    page, out = served
    # Padded by the build to one size (padding.py): what plays here is the padded file.
    assert (out / "blink.mp4").stat().st_size == (out / "smile.webm").stat().st_size
    info = page.evaluate(PLAY, name)
    assert (info["w"], info["h"]) == (320, 240)
    manifest = (out / "manifest.csv").read_text().splitlines()
    frames = next(int(line.split(",")[4]) for line in manifest if f",{name}," in line)
    assert info["duration"] == pytest.approx(frames / 30, abs=0.05)
    assert info["frames"] >= frames - 2
