// What a trial of clips is, whatever it asks: the base of the rating trial (trial.js) and the
// choice trial (choice.js). Like a jsPsych plugin, a trial type declares its parameters and the
// data it records (`info`), and a trial resolves once, with that data, when the participant has
// answered (`finish`, jsPsych's finishTrial), or with null when the page stops it.
//
// The base fetches the clips whole (retrying until they load), decodes them to their first frame,
// says how to play them (or plays them at once, as the design says), decides whether a play may
// start, measures the first play's delay and the frames dropped, and times the answer. A trial
// whose clips already played (`played`: the withdraw dialog or a reload stopped it after a play)
// opens its answer at once, as it was (plays.js).

import { isTouch } from "../participant/device.js";
import { t } from "../messages.js";
import { playRecord, sinceOpened } from "./plays.js";

const RELOAD_CLIP_MS = 3000;

// A trial type as the timeline runs it: `info`, `run(display, params, options)`, the parameters
// it takes from the page config for one trial of the schedule (`parameters(trial, config)`, beside
// those every clip trial takes: index, progress, playback, clip_width_px, notice, played) and the
// clips of a trial (`clipsOf(trial)`, fetched ahead).
export function clipTrialType(info, Type, { parameters, clipsOf }) {
  const run = (display, params, options) => runClipTrial(Type, display, params, options);
  return { info, run, parameters, clipsOf };
}

// Resolves to the trial's data once answered, or to null if `signal` aborts it first.
// `onPlayed(record)` is told each completed play (plays.js's record).
export function runClipTrial(Type, display, params, options = {}) {
  const { clips, onEvent = () => {}, onPlayed = () => {}, signal } = options;
  return new Promise((resolve) => {
    if (signal?.aborted) return resolve(null);
    const trial = new Type(display, params, { clips, onEvent, onPlayed }, resolve);
    signal?.addEventListener("abort", () => trial.end(null), { once: true });
    trial.start();
  });
}

// Clips at the design's physical width once the screen is calibrated (not scaled to the window,
// which the stylesheet otherwise does), else at their own size.
export function sizeVideo(video, widthPx) {
  Object.assign(video.style, {
    width: widthPx ? `${widthPx}px` : "",
    maxWidth: widthPx ? "none" : "",
    maxHeight: widthPx ? "none" : "",
    height: widthPx ? "auto" : "",
  });
}

// A trial's clips may be played when they are loaded and not playing, before the answer: the
// first play once the trial is ready, later ones as far as the design's playback allows.
export function mayPlay(trial, playback, phase) {
  if (trial.ended || trial.playing || trial.answered) return false;
  if (phase === "loading") return false;
  if (trial.plays === 0) return phase === "ready";
  return playback.replays && trial.plays < playback.max_plays;
}

export const droppedOf = (video) => video.getVideoPlaybackQuality?.().droppedVideoFrames ?? 0;

export class ClipTrial {
  // `texts`: the catalog's prefix of the type's prompts ("trial", "choice"); `videos`: the ids of
  // its video elements, one for each of `urls`, its clips.
  constructor(display, params, { clips, onEvent, onPlayed }, resolve, { texts, videos, urls }) {
    this.el = (id) => display.querySelector(`#${id}`);
    this.doc = display.ownerDocument;
    this.videos = videos.map(this.el);
    this.prompt = this.el("prompt");
    this.notice = this.el("notice");
    Object.assign(this, { params, clips, onEvent, onPlayed, resolve, texts, urls });
    this.plays = 0;
    this.playing = this.open = this.answered = this.ended = false;
    this.timers = new Set();
    this.listeners = [];
    this.phase("loading");
    this.el("progress").textContent = params.progress;
    this.say(params.notice || "");
  }

  // The type's own listeners, with the page's keys (to `onKey`); removed when the trial ends.
  listen(listeners) {
    this.listeners = [[this.doc, "keydown", (event) => this.onKey(event)], ...listeners];
    for (const [target, type, listener] of this.listeners) target.addEventListener(type, listener);
  }

  // A message under the clip until the answer (read out at once: role=alert).
  say(text) {
    this.notice.textContent = text;
    this.notice.hidden = !text;
  }

  phase(name) {
    this.doc.body.dataset.trial = String(this.params.index);
    this.doc.body.dataset.phase = name;
  }

  // Resolves after `ms`, unless the trial ends first (then never).
  wait(ms) {
    return new Promise((resolve) => {
      const timer = setTimeout(() => {
        this.timers.delete(timer);
        resolve();
      }, ms);
      this.timers.add(timer);
    });
  }

  async start() {
    for (const video of this.videos) sizeVideo(video, this.params.clip_width_px);
    this.prompt.textContent = t(`${this.texts}.loading`);
    while (!(await this.load())) {
      if (this.ended) return;
      this.prompt.textContent = t(`${this.texts}.load_failed`);
      await this.wait(RELOAD_CLIP_MS);
      if (this.ended) return;
    }
    if (this.ended) return;
    if (this.params.played) return this.reopen(this.params.played);
    this.shownAt = new Date().toISOString();
    const { self_initiated: selfInitiated, start_key: key } = this.params.playback;
    const play = this.touch()
      ? t(`${this.texts}.play_touch`)
      : t(`${this.texts}.play_keys`, { key: t(`key.${key}`) });
    this.prompt.textContent = selfInitiated ? play : "";
    this.ready();
    this.phase("ready");
    if (!selfInitiated) this.play();
  }

  // Every clip, fetched whole and decoded to its first frame, before the trial may start.
  async load() {
    try {
      const objectUrls = await Promise.all(this.urls.map((url) => this.clips.load(url)));
      if (this.ended) return true;
      await Promise.all(this.videos.map((video, at) => decode(video, objectUrls[at])));
      return true;
    } catch {
      return false;
    }
  }

  // Whether the page is used with a finger (the prompts say "Tap" instead of "Press").
  touch() {
    return isTouch(this.doc.defaultView);
  }

  canPlay() {
    return mayPlay(this, this.params.playback, this.doc.body.dataset.phase);
  }

  // The key that plays the clips (the design's start key).
  isStartKey(event) {
    return event.key === (this.params.playback.start_key === "Space" ? " " : "Enter");
  }

  // A play begins: the frames dropped so far, and (first play only) the delay from the key
  // press to the first clip's first frame on the screen.
  beginPlay(pressedAt) {
    this.droppedBefore = this.dropped();
    const video = this.videos[0];
    if (this.plays !== 1 || !video.requestVideoFrameCallback) return;
    video.requestVideoFrameCallback((now, frame) => {
      const shown = frame.presentationTime || now;
      this.playDelayMs = Math.max(0, Math.round((shown - pressedAt) * 10) / 10);
    });
  }

  dropped() {
    return this.videos.reduce((sum, video) => sum + droppedOf(video), 0);
  }

  // A play has ended: the frames it dropped are counted, and answering opens (its time is kept
  // from the first opening).
  played() {
    this.playing = false;
    this.droppedFrames = (this.droppedFrames ?? 0) + this.dropped() - this.droppedBefore;
    if (!this.open) {
      this.open = true;
      this.enabledPerf = performance.now();
      this.enabledAt = new Date().toISOString();
    }
    this.onPlayed(playRecord(this));
  }

  // The clips played before this run of the trial (`before`, plays.js's record): no play again
  // unless the design allows one more, and the answer is timed from when it first opened.
  reopen(before) {
    this.plays = before.plays;
    this.shownAt = before.shown_at ?? new Date().toISOString();
    this.playDelayMs = before.play_delay_ms ?? undefined;
    this.droppedFrames = before.dropped_frames ?? undefined;
    this.open = true;
    this.enabledPerf = performance.now() - sinceOpened(before);
    this.enabledAt = before.rating_enabled_at ?? new Date().toISOString();
    this.openAnswer();
  }

  // The one way a trial ends with an answer: `value` (and the type's `extra` fields) with what
  // every clip trial records. Nothing while answering is not open.
  finish(value, extra = {}) {
    if (this.ended || !this.open || this.playing || this.answered) return;
    this.answered = true;
    this.phase("answered");
    this.end({
      trial_index: this.params.index,
      value,
      ...extra,
      rt_ms: Math.round((performance.now() - this.enabledPerf) * 10) / 10,
      plays: this.plays,
      play_delay_ms: this.playDelayMs ?? null,
      dropped_frames: this.droppedFrames ?? null,
      shown_at: this.shownAt,
      rating_enabled_at: this.enabledAt,
      responded_at: new Date().toISOString(),
    });
  }

  // The type closes its answer (`close`), then the clips are let go and the trial resolves.
  end(data) {
    if (this.ended) return;
    // Stopped in the middle of a play: that play is not counted (the trial starts it again).
    if (this.playing && data === null) this.onEvent("play_cut", { plays: this.plays - 1 });
    this.ended = true;
    for (const timer of this.timers) clearTimeout(timer);
    for (const [target, type, listener] of this.listeners) {
      target.removeEventListener(type, listener);
    }
    for (const video of this.videos) video.pause();
    this.close();
    this.say("");
    for (const url of this.urls) this.clips.release(url);
    this.resolve(data);
  }

  // The type shows its clips ready to be played (they are loaded, at their first frame).
  ready() {}

  // The type opens its answer (the clips have played).
  openAnswer() {}

  close() {}
}

// `video` showing `objectUrl`, decoded to its first frame.
function decode(video, objectUrl) {
  return new Promise((resolve, reject) => {
    video.onloadeddata = () => resolve();
    video.onerror = () => reject(new Error("a clip cannot be decoded"));
    video.src = objectUrl;
    video.load();
  });
}
