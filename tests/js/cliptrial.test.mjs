// The clip trial (cliptrial.js) that the rating and the choice trial are built on, run as the
// choice trial on the fake page with fake videos: it loads, plays on the start key, opens the
// answer, and ends once, with the data it declares, or with null when the page stops it.

import assert from "node:assert/strict";
import { afterEach, beforeEach, mock, test } from "node:test";
import { info as choiceInfo, runChoice } from "../../web/static/trials/choice.js";
import { mayPlay } from "../../web/static/trials/cliptrial.js";
import { t } from "../../web/static/messages.js";
import { info as ratingInfo } from "../../web/static/trials/trial.js";
import { fakePage } from "./fake-dom.mjs";
import { fakeWindow, idle } from "./fakes.mjs";

// The page's videos, decoding at once and ending a play when the test says (`end(video)`).
function withVideos(document) {
  const videos = ["clip", "clip-2"].map((id) => document.getElementById(id));
  for (const video of videos) {
    Object.assign(video, {
      played: 0,
      paused: true,
      load: () => video.onloadeddata(),
      play: async () => {
        video.played += 1;
        video.paused = false;
      },
      pause: () => (video.paused = true),
    });
  }
  const end = (video) => video.dispatchEvent({ type: "ended" });
  return { videos, end };
}

function choicePage() {
  const document = fakePage();
  document.defaultView = fakeWindow();
  const { videos, end } = withVideos(document);
  for (const id of ["choice-question", "choose-1", "choose-2"]) {
    const part = document.createElement(id.startsWith("choose") ? "button" : "p");
    part.id = id;
    document.getElementById("choice").append(part);
  }
  const released = [];
  const clips = { load: async (url) => `blob:${url}`, release: (url) => released.push(url) };
  return { document, videos, end, clips, released };
}

const PARAMS = {
  index: 3,
  clip_urls: ["/clips/a.mp4", "/clips/b.mp4"],
  progress: "Trial 4 of 10",
  choice: { question: "Which one?", presentation: "sequential", gap_ms: 500 },
  playback: { self_initiated: true, start_key: "Space", replays: false, max_plays: 1 },
  clip_width_px: null,
  notice: "",
};
beforeEach(() => mock.timers.enable({ apis: ["setTimeout"] }));
afterEach(() => mock.timers.reset());

const key = (document, name) =>
  document.dispatchEvent({ type: "keydown", key: name, preventDefault() {} });

test("both trial types declare the same recorded fields", () => {
  const fields = Object.keys(ratingInfo.data).filter((field) => field !== "scales");
  assert.deepEqual(Object.keys(choiceInfo.data), fields);
  assert.equal(ratingInfo.name, "rate-clip");
  assert.equal(choiceInfo.name, "choose-clip");
});

test("loaded, played on the start key, answered once: the data it declares", async () => {
  const { document, videos, end, clips, released } = choicePage();
  const trial = runChoice(document.getElementById("screen-trial"), PARAMS, { clips });
  await idle();
  assert.equal(document.body.dataset.phase, "ready");
  assert.equal(document.body.dataset.trial, "3");
  const prompt = document.getElementById("prompt");
  assert.equal(prompt.textContent, t("choice.play_keys", { key: t("key.Space") }));
  assert.equal(videos[0].src, "blob:/clips/a.mp4");
  key(document, "1"); // not before the clips have played
  key(document, " ");
  await idle();
  assert.equal(document.body.dataset.phase, "playing");
  assert.equal(prompt.textContent, t("choice.playing_first"));
  end(videos[0]);
  await idle();
  assert.equal(prompt.textContent, "", "the blank gap between the clips");
  assert.ok(videos.every((video) => video.classList.contains("off")));
  mock.timers.tick(500);
  await idle();
  assert.equal(prompt.textContent, t("choice.playing_second"));
  end(videos[1]);
  await idle();
  assert.equal(document.body.dataset.phase, "answering");
  assert.equal(document.getElementById("choose-2").disabled, false);
  key(document, "j");
  key(document, "f"); // a second answer changes nothing
  const data = await trial;
  assert.deepEqual(Object.keys(data), Object.keys(choiceInfo.data));
  assert.equal(data.trial_index, 3);
  assert.equal(data.value, 2);
  assert.equal(data.plays, 1);
  assert.equal(data.play_delay_ms, null);
  assert.equal(data.dropped_frames, 0);
  assert.ok(data.rt_ms >= 0 && data.shown_at <= data.rating_enabled_at);
  assert.equal(document.body.dataset.phase, "answered");
  assert.deepEqual(released, PARAMS.clip_urls);
  assert.deepEqual(document.listeners, [], "its keys are let go");
  assert.ok(videos.every((video) => video.paused));
});

test("a trial the page stops resolves to null and lets its clips go", async () => {
  const { document, clips, released } = choicePage();
  const abort = new AbortController();
  const trial = runChoice(document.getElementById("screen-trial"), PARAMS, {
    clips,
    signal: abort.signal,
  });
  await idle();
  abort.abort();
  assert.equal(await trial, null);
  assert.deepEqual(released, PARAMS.clip_urls);
  key(document, " ");
  assert.equal(document.body.dataset.phase, "ready");
});

test("a play may start once ready, and again only as far as the design allows", () => {
  const once = { replays: false, max_plays: 1 };
  const twice = { replays: true, max_plays: 2 };
  const trial = (plays, more = {}) => ({ plays, ended: false, playing: false, ...more });
  assert.equal(mayPlay(trial(0), once, "loading"), false);
  assert.equal(mayPlay(trial(0), once, "ready"), true);
  assert.equal(mayPlay(trial(1), once, "rating"), false);
  assert.equal(mayPlay(trial(1), twice, "rating"), true);
  assert.equal(mayPlay(trial(2), twice, "rating"), false);
  assert.equal(mayPlay(trial(1, { playing: true }), twice, "playing"), false);
  assert.equal(mayPlay(trial(1, { answered: true }), twice, "answered"), false);
});
