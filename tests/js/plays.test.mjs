// A trial's plays kept past the trial on the screen (plays.js): a choice trial run again after
// its clips played opens its answer at once, with its plays and its first opening's time; the
// timeline keeps each play (in storage and as a `played` event) and hands it to the trial's next
// run, after the withdraw dialog (gone back to by "No, go on" or Escape) or from the server's
// state after a reload.

import assert from "node:assert/strict";
import { afterEach, beforeEach, mock, test } from "node:test";
import { runChoice } from "../../web/static/trials/choice.js";
import { playedBefore, sinceOpened } from "../../web/static/trials/plays.js";
import { runTrialAt } from "../../web/static/timeline.js";
import { askWithdraw, onWithdrawKey } from "../../web/static/participant/withdrawal.js";
import { fakePage } from "./fake-dom.mjs";
import { fakePlugin, fakeSession, fakeWindow, idle, sent, sessionState } from "./fakes.mjs";

beforeEach(() => mock.timers.enable({ apis: ["setTimeout", "Date"], now: 1_000_000 }));
afterEach(() => mock.timers.reset());

const OPENED = new Date(1_000_000).toISOString();
const RECORD = {
  trial_index: 3,
  plays: 1,
  shown_at: new Date(990_000).toISOString(),
  rating_enabled_at: OPENED,
  play_delay_ms: 12.5,
  dropped_frames: 0,
};

test("what a trial played before: this browser's record, or more plays the server knows of", () => {
  assert.equal(playedBefore(null, 3), null, "never played");
  assert.equal(playedBefore(RECORD, 4), null, "the record is another trial's");
  assert.deepEqual(playedBefore(RECORD, 3), RECORD);
  assert.equal(playedBefore(RECORD, 3, 2).plays, 2);
  assert.equal(playedBefore(RECORD, 3, 2).rating_enabled_at, OPENED);
  const fromServer = playedBefore(null, 5, 1);
  assert.equal(fromServer.plays, 1);
  assert.equal(fromServer.trial_index, 5);
  assert.equal(fromServer.rating_enabled_at, null, "unknown here: timed from now");
  assert.equal(sinceOpened(RECORD, 1_004_000), 4000);
  assert.equal(sinceOpened(fromServer, 1_004_000), 0);
});

// The choice trial's page with videos that play at once and end when told.
function choicePage() {
  const document = fakePage();
  document.defaultView = fakeWindow();
  const videos = ["clip", "clip-2"].map((id) => document.getElementById(id));
  for (const video of videos) {
    Object.assign(video, {
      played: 0,
      load: () => video.onloadeddata(),
      play: async () => (video.played += 1),
      pause: () => {},
    });
  }
  for (const id of ["choice-question", "choose-1", "choose-2"]) {
    const part = document.createElement(id.startsWith("choose") ? "button" : "p");
    part.id = id;
    document.getElementById("choice").append(part);
  }
  const clips = { load: async (url) => `blob:${url}`, release: () => {} };
  return { document, videos, clips };
}

const PARAMS = {
  index: 3,
  clip_urls: ["/clips/a.mp4", "/clips/b.mp4"],
  progress: "Trial 4 of 10",
  choice: { question: "Which one?", presentation: "side_by_side", gap_ms: 0 },
  playback: { self_initiated: true, start_key: "Space", replays: false, max_plays: 1 },
  clip_width_px: null,
  notice: "",
  played: null,
};
const key = (document, name) =>
  document.dispatchEvent({ type: "keydown", key: name, preventDefault() {} });

test("a trial run again after its one play answers at once, timed from the play", async () => {
  const { document, videos, clips } = choicePage();
  const screen = document.getElementById("screen-trial");
  // Answering first opened 4 s ago (the page's clock: the trial's own time starts now).
  const before = { ...RECORD, rating_enabled_at: new Date(996_000).toISOString() };
  const trial = runChoice(screen, { ...PARAMS, played: before }, { clips });
  await idle();
  assert.equal(document.body.dataset.phase, "answering");
  key(document, " "); // the start key: no second play on `replays: false`
  await idle();
  assert.deepEqual(
    videos.map((video) => video.played),
    [0, 0],
  );
  key(document, "2");
  const data = await trial;
  assert.equal(data.plays, 1);
  assert.ok(data.rt_ms >= 4000 && data.rt_ms < 5000, "from the first opening, not this run");
  assert.equal(data.rating_enabled_at, before.rating_enabled_at);
  assert.equal(data.shown_at, RECORD.shown_at);
  assert.equal(data.play_delay_ms, 12.5);
});

test("each completed play is told; a play cut off by the page is not counted", async () => {
  const { document, videos, clips } = choicePage();
  const screen = document.getElementById("screen-trial");
  const records = [];
  const events = [];
  const onPlayed = (record) => records.push(record);
  const onEvent = (...event) => events.push(event);
  const twice = { ...PARAMS, playback: { ...PARAMS.playback, replays: true, max_plays: 2 } };
  const abort = new AbortController();
  const trial = runChoice(screen, twice, { clips, onPlayed, onEvent, signal: abort.signal });
  await idle();
  key(document, " ");
  await idle();
  for (const video of videos) video.dispatchEvent({ type: "ended" });
  await idle();
  assert.equal(records.length, 1);
  assert.equal(records[0].trial_index, 3);
  assert.equal(records[0].plays, 1);
  assert.equal(records[0].rating_enabled_at, OPENED);
  key(document, " "); // the replay the design allows, stopped by the withdraw dialog
  await idle();
  abort.abort();
  assert.equal(await trial, null);
  assert.equal(records.length, 1);
  assert.deepEqual(events, [["play_cut", { plays: 1 }]]);
});

// A trial type that plays when the test says (`play()`), as the clip trials tell the timeline.
function playingPlugin() {
  const plugin = fakePlugin();
  const run = plugin.run;
  plugin.run = (display, params, options) => {
    const ran = run(display, params, options);
    const last = plugin.runs.at(-1);
    last.play = (plays = 1) => {
      const record = { ...RECORD, trial_index: params.index, plays };
      options.onPlayed(record);
    };
    return ran;
  };
  return plugin;
}

function playingSession(state = sessionState()) {
  const page = fakeSession();
  page.session.plugins = { rating: playingPlugin() };
  return { ...page, plugin: page.session.plugins.rating, state };
}

test("the withdraw dialog closed by Escape runs the trial again without its play", async () => {
  const { session, document, plugin, server, state } = playingSession();
  await session.useState(state);
  runTrialAt(session, 0);
  await idle();
  assert.equal(plugin.runs[0].params.played, null);
  plugin.runs[0].play();
  askWithdraw(session);
  assert.equal(plugin.runs[0].aborted, true);
  onWithdrawKey(session, { key: "Enter", preventDefault() {} }); // only Escape closes it
  assert.equal(document.body.dataset.screen, "withdraw");
  let prevented = false;
  onWithdrawKey(session, { key: "Escape", preventDefault: () => (prevented = true) });
  await idle();
  assert.equal(prevented, true);
  assert.equal(document.body.dataset.screen, "trial");
  assert.equal(document.activeElement, null, "on the page, where the trial's keys work");
  assert.equal(plugin.runs[1].params.index, 0);
  assert.equal(plugin.runs[1].params.played.plays, 1);
  plugin.runs[1].answer(4);
  await idle();
  assert.equal(plugin.runs[2].params.played, null, "the next trial has not played");
  // Told once: carried by the trial's answer (outbox.js), not sent alone.
  assert.deepEqual(
    sent(server, "/events").filter((request) => request.body.kind === "played"),
    [],
  );
  const carried = sent(server, "/responses").flatMap((request) => request.body.events ?? []);
  assert.deepEqual(
    carried.map((event) => [event.kind, event.trial_index, event.detail]),
    [["played", 0, { plays: 1 }]],
  );
});

test("after a reload the server's count of the due trial's plays is enough", async () => {
  const { session, plugin, storage, state } = playingSession(
    sessionState({ next_index: 2, due_plays: 1 }),
  );
  await session.useState(state);
  runTrialAt(session, 2);
  await idle();
  assert.equal(plugin.runs[0].params.played.plays, 1);
  // Without the server's count, this browser's own record of the play says it.
  plugin.runs[0].play();
  const again = playingSession(sessionState({ next_index: 2 }));
  again.storage.setItem(
    "perceptlab.demo.played.tok",
    storage.getItem("perceptlab.demo.played.tok"),
  );
  await again.session.useState(again.state);
  runTrialAt(again.session, 2);
  await idle();
  assert.equal(again.plugin.runs[0].params.played.plays, 1);
  assert.equal(again.plugin.runs[0].params.played.rating_enabled_at, OPENED);
});
