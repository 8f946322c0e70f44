// One trial of the "choose-clip" type (two-alternative forced choice): both clips are fetched
// whole, then played one after the other with a blank gap between them (or side by side,
// together), and the participant says which one: the first or the second. Like trial.js it
// declares its parameters and the data it records, and `runChoice` resolves once, with that
// data, when the participant has answered.

import { isTouch } from "./device.js";
import { t } from "./messages.js";
import { mayPlay, sizeVideo } from "./playback.js";

export const info = {
  name: "choose-clip",
  parameters: {
    index: "the trial's index in the participant's schedule",
    clip_urls: "the two clips, in the order they are shown",
    progress: "the progress line shown above the clips",
    choice: "the design's choice: {question, presentation: sequential | side_by_side, gap_ms}",
    playback: "the design's playback: {self_initiated, start_key, replays, max_plays}",
    clip_width_px: "a clip's width on the screen in CSS pixels, or null for its own size",
    notice: "a message shown until the answer, e.g. why an earlier answer was not stored",
  },
  // The same recorded fields as a rating trial (the session adds the idempotency key).
  data: {
    trial_index: "the trial's index",
    value: "the position chosen: 1 (the clip shown first) or 2 (the clip shown second)",
    rt_ms: "from the moment answering opened (the second clip ended) to the answer",
    plays: "how often the pair was played",
    play_delay_ms: "key press to the first clip's first frame on screen, first play",
    dropped_frames: "frames the browser dropped while playing both clips (null if unknown)",
    shown_at: "when both clips were ready to play (ISO-8601)",
    rating_enabled_at: "when answering opened",
    responded_at: "when the answer was given",
  },
};

const RELOAD_CLIP_MS = 3000;
// The answer keys: the digit of the position, or F / J (the home row's index fingers).
const ANSWER_KEYS = { 1: 1, f: 1, 2: 2, j: 2 };

// Resolves to the trial's data once answered, or to null if `signal` aborts it first.
export function runChoice(display, params, { clips, onEvent = () => {}, signal } = {}) {
  return new Promise((resolve) => {
    const trial = new ChoiceTrial(display, params, clips, onEvent, resolve);
    if (signal?.aborted) return resolve(null);
    signal?.addEventListener("abort", () => trial.end(null), { once: true });
    trial.start();
  });
}

class ChoiceTrial {
  constructor(display, params, clips, onEvent, resolve) {
    const el = (id) => display.querySelector(`#${id}`);
    this.stage = el("stage");
    this.videos = [el("clip"), el("clip-2")];
    this.labels = [el("clip-label-1"), el("clip-label-2")];
    this.buttons = [el("choose-1"), el("choose-2")];
    this.prompt = el("prompt");
    this.notice = el("notice");
    this.answerBox = el("choice");
    Object.assign(this, { params, clips, onEvent, resolve });
    this.sideBySide = params.choice.presentation === "side_by_side";
    this.plays = 0;
    this.droppedFrames = null;
    this.playing = this.answerable = this.answered = this.ended = false;
    this.timers = new Set();
    this.phase("loading");
    this.stage.dataset.presentation = params.choice.presentation;
    el("progress").textContent = params.progress;
    el("choice-question").textContent = params.choice.question;
    this.say(params.notice || "");
    this.show([]);
    this.setAnswerable(false);
    this.listeners = [
      [document, "keydown", (event) => this.onKey(event)],
      [this.stage, "click", (event) => this.play(event.timeStamp)],
      ...this.buttons.map((button, at) => [button, "click", () => this.answer(at + 1)]),
    ];
    for (const [target, type, listener] of this.listeners) target.addEventListener(type, listener);
  }

  say(text) {
    this.notice.textContent = text;
    this.notice.hidden = !text;
  }

  phase(name) {
    document.body.dataset.trial = String(this.params.index);
    document.body.dataset.phase = name;
  }

  // Which clips (1, 2) are on the screen now; side by side, both always are, and so are their
  // labels. One after the other, the clips share one place: a blank stage shows neither.
  show(positions) {
    this.videos.forEach((video, at) => {
      const on = this.sideBySide || positions.includes(at + 1);
      video.classList.toggle("off", !on);
      this.labels[at].classList.toggle("off", !on);
    });
  }

  setAnswerable(open) {
    for (const button of this.buttons) button.disabled = !open;
    this.answerBox.classList.toggle("disabled", !open);
  }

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
    this.sizeClips();
    this.prompt.textContent = t("choice.loading");
    while (!(await this.load())) {
      if (this.ended) return;
      this.prompt.textContent = t("choice.load_failed");
      await this.wait(RELOAD_CLIP_MS);
      if (this.ended) return;
    }
    if (this.ended) return;
    this.shownAt = new Date().toISOString();
    const { self_initiated: selfInitiated, start_key: key } = this.params.playback;
    const play = isTouch()
      ? t("choice.play_touch")
      : t("choice.play_keys", { key: t(`key.${key}`) });
    this.prompt.textContent = selfInitiated ? play : "";
    this.phase("ready");
    if (!selfInitiated) this.play();
  }

  // Both clips, fetched whole and decoded to their first frame, before the trial may start.
  async load() {
    try {
      const urls = this.params.clip_urls;
      const objectUrls = await Promise.all(urls.map((url) => this.clips.load(url)));
      if (this.ended) return true;
      await Promise.all(
        this.videos.map(
          (video, at) =>
            new Promise((resolve, reject) => {
              video.onloadeddata = () => resolve();
              video.onerror = () => reject(new Error("a clip cannot be decoded"));
              video.src = objectUrls[at];
              video.load();
            }),
        ),
      );
      return true;
    } catch {
      return false;
    }
  }

  sizeClips() {
    for (const video of this.videos) sizeVideo(video, this.params.clip_width_px);
  }

  canPlay() {
    return mayPlay(this, this.params.playback);
  }

  async play(pressedAt = performance.now()) {
    if (!this.canPlay()) return;
    this.playing = true;
    this.plays += 1;
    this.setAnswerable(false);
    this.phase("playing");
    const dropped = () => this.videos.reduce((sum, video) => sum + droppedOf(video), 0);
    const before = dropped();
    this.measureDelay(pressedAt);
    try {
      if (this.sideBySide) {
        this.prompt.textContent = t("choice.playing_both");
        await Promise.all(this.videos.map((video) => playToEnd(video)));
      } else {
        this.show([1]);
        this.prompt.textContent = t("choice.playing_first");
        await playToEnd(this.videos[0]);
        if (this.ended) return;
        this.show([]);
        this.prompt.textContent = "";
        await this.wait(this.params.choice.gap_ms);
        if (this.ended) return;
        this.show([2]);
        this.prompt.textContent = t("choice.playing_second");
        await playToEnd(this.videos[1]);
      }
    } catch (error) {
      if (this.ended) return;
      for (const video of this.videos) video.pause();
      this.playing = false;
      this.plays -= 1;
      this.show([]);
      this.onEvent("play_failed", { reason: String(error) });
      this.prompt.textContent = t(isTouch() ? "choice.play_failed_touch" : "choice.play_failed");
      this.phase(this.answerable ? "answering" : "ready");
      if (this.answerable) this.setAnswerable(true);
      return;
    }
    if (this.ended) return;
    this.droppedFrames = (this.droppedFrames ?? 0) + dropped() - before;
    this.playing = false;
    this.opened();
  }

  // Key press to the first clip's first frame on the screen (first play only).
  measureDelay(pressedAt) {
    const video = this.videos[0];
    if (this.plays !== 1 || !video.requestVideoFrameCallback) return;
    video.requestVideoFrameCallback((now, frame) => {
      const shown = frame.presentationTime || now;
      this.playDelayMs = Math.max(0, Math.round((shown - pressedAt) * 10) / 10);
    });
  }

  // Both clips have played: answering opens (its time is kept from the first opening).
  opened() {
    this.show([]);
    this.phase("answering");
    if (!this.answerable) {
      this.answerable = true;
      this.enabledPerf = performance.now();
      this.enabledAt = new Date().toISOString();
    }
    this.setAnswerable(true);
    this.answerBox.scrollIntoView?.({ block: "nearest" });
    const how = isTouch() ? t("choice.answer_touch") : t("choice.answer_keys");
    const again = isTouch() ? "choice.replay_touch" : "choice.replay";
    const replay = this.canPlay() ? ` ${t(again)}` : "";
    this.prompt.textContent = `${how}${replay}`;
  }

  onKey(event) {
    if (event.repeat || this.ended || event.ctrlKey || event.metaKey || event.altKey) return;
    const key = this.params.playback.start_key === "Space" ? " " : "Enter";
    const position = ANSWER_KEYS[event.key.toLowerCase()];
    if (event.key === key && this.canPlay()) {
      event.preventDefault();
      this.play(event.timeStamp);
    } else if (position && this.answerable && !this.playing && !this.answered) {
      event.preventDefault();
      this.answer(position);
    }
  }

  answer(position) {
    if (this.ended || !this.answerable || this.playing || this.answered) return;
    this.answered = true;
    this.phase("answered");
    this.end({
      trial_index: this.params.index,
      value: position,
      rt_ms: Math.round((performance.now() - this.enabledPerf) * 10) / 10,
      plays: this.plays,
      play_delay_ms: this.playDelayMs ?? null,
      dropped_frames: this.droppedFrames,
      shown_at: this.shownAt,
      rating_enabled_at: this.enabledAt,
      responded_at: new Date().toISOString(),
    });
  }

  end(data) {
    if (this.ended) return;
    this.ended = true;
    for (const timer of this.timers) clearTimeout(timer);
    for (const [target, type, listener] of this.listeners) {
      target.removeEventListener(type, listener);
    }
    for (const video of this.videos) video.pause();
    this.setAnswerable(false);
    this.say("");
    for (const url of this.params.clip_urls) this.clips.release(url);
    this.resolve(data);
  }
}

function droppedOf(video) {
  return video.getVideoPlaybackQuality?.().droppedVideoFrames ?? 0;
}

// Plays `video` from its start; resolves when it has ended, rejects if it cannot start.
function playToEnd(video) {
  return new Promise((resolve, reject) => {
    video.addEventListener("ended", () => resolve(), { once: true });
    video.currentTime = 0;
    video.play().catch(reject);
  });
}
