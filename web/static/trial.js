// One trial of the "rate-clip" type: the clip is fetched whole, played (on a key press or a click
// when the design says so, replayed as far as it allows), then rated. Like a jsPsych plugin, the
// type declares its parameters and the data it records, and `runTrial` resolves once, with that
// data, when the participant has answered (jsPsych's finishTrial).

import { isTouch } from "./device.js";
import { t } from "./messages.js";
import { mayPlay, sizeVideo } from "./playback.js";
import { buildLikert, buildSlider } from "./rating.js";
import { buildScales } from "./scales.js";

export const info = {
  name: "rate-clip",
  parameters: {
    index: "the trial's index in the participant's schedule",
    clip_url: "the clip to play",
    progress: "the progress line shown above the clip",
    scale: "the design's scale: {type: likert, points, anchors, question} or {type: slider, ...}",
    scales: "the design's several scales (each a scale with a name), or null for one",
    playback: "the design's playback: {self_initiated, start_key, replays, max_plays}",
    clip_width_px: "the clip's width on the screen in CSS pixels, or null for its own size",
    notice: "a message shown until the answer, e.g. why an earlier answer was not stored",
  },
  // What the trial resolves to: the response body, except its idempotency key (the session adds
  // it, once per answer, so every retry of the answer carries the same key).
  data: {
    trial_index: "the trial's index",
    value: "the rating, on the design's scale (the first scale's with several)",
    scales: "with several scales: {name: rating} for each (absent with one scale)",
    rt_ms: "from the moment the rating opened (the clip ended) to the answer",
    plays: "how often the clip was played",
    play_delay_ms: "key press to the clip's first frame on screen, first play (null if unknown)",
    dropped_frames: "frames the browser dropped while playing (null if unknown)",
    shown_at: "when the clip was ready to play (ISO-8601)",
    rating_enabled_at: "when the rating opened",
    responded_at: "when the answer was given",
  },
};

const RELOAD_CLIP_MS = 3000;

// Resolves to the trial's data once answered, or to null if `signal` aborts it first.
export function runTrial(display, params, { clips, onEvent = () => {}, signal } = {}) {
  return new Promise((resolve) => {
    const trial = new ClipTrial(display, params, clips, onEvent, resolve);
    if (signal?.aborted) return resolve(null);
    signal?.addEventListener("abort", () => trial.end(null), { once: true });
    trial.start();
  });
}

class ClipTrial {
  constructor(display, params, clips, onEvent, resolve) {
    const el = (id) => display.querySelector(`#${id}`);
    this.video = el("clip");
    this.prompt = el("prompt");
    this.notice = el("notice");
    this.rating = el("rating");
    Object.assign(this, { params, clips, onEvent, resolve });
    this.plays = 0;
    this.playing = this.ratable = this.answered = this.ended = false;
    this.phase("loading");
    el("progress").textContent = params.progress;
    this.say(params.notice || "");
    const say = (text) => this.say(text);
    const question = el("question");
    question.hidden = Boolean(params.scales);
    if (params.scales) {
      // Each scale names its own group; the value sent is the first scale's.
      question.textContent = "";
      const onAnswer = (values) => this.answer(values[params.scales[0].name], values);
      this.widget = buildScales(el("rating-widget"), params.scales, onAnswer, say);
    } else {
      question.textContent = params.scale.question;
      const build = params.scale.type === "likert" ? buildLikert : buildSlider;
      const onAnswer = (value) => this.answer(value);
      this.widget = build(el("rating-widget"), params.scale, onAnswer, "question", say);
    }
    this.widget.setEnabled(false);
    this.widget.reset();
    this.rating.classList.add("disabled");
    this.listeners = [
      [document, "keydown", (event) => this.onKey(event)],
      [this.video, "ended", () => this.clipEnded()],
      [this.video, "click", (event) => this.play(event.timeStamp)],
    ];
    for (const [target, type, listener] of this.listeners) target.addEventListener(type, listener);
  }

  // A message under the clip until the answer (read out at once: role=alert).
  say(text) {
    this.notice.textContent = text;
    this.notice.hidden = !text;
  }

  phase(name) {
    document.body.dataset.trial = String(this.params.index);
    document.body.dataset.phase = name;
  }

  async start() {
    this.sizeClip();
    this.prompt.textContent = t("trial.loading");
    while (!(await this.load())) {
      if (this.ended) return;
      this.prompt.textContent = t("trial.load_failed");
      await new Promise((resolve) => setTimeout(resolve, RELOAD_CLIP_MS));
      if (this.ended) return;
    }
    if (this.ended) return;
    this.shownAt = new Date().toISOString();
    const { self_initiated: selfInitiated, start_key: key } = this.params.playback;
    const play = isTouch() ? t("trial.play_touch") : t("trial.play_keys", { key: t(`key.${key}`) });
    this.prompt.textContent = selfInitiated ? play : "";
    this.phase("ready");
    if (!selfInitiated) this.play();
  }

  async load() {
    try {
      const objectUrl = await this.clips.load(this.params.clip_url);
      if (this.ended) return true;
      await new Promise((resolve, reject) => {
        this.video.onloadeddata = () => resolve();
        this.video.onerror = () => reject(new Error("the clip cannot be decoded"));
        this.video.src = objectUrl;
        this.video.load();
      });
      return true;
    } catch {
      return false;
    }
  }

  sizeClip() {
    sizeVideo(this.video, this.params.clip_width_px);
  }

  canPlay() {
    return mayPlay(this, this.params.playback);
  }

  play(pressedAt = performance.now()) {
    if (!this.canPlay()) return;
    this.playing = true;
    this.plays += 1;
    this.measurePlayback(pressedAt);
    this.phase("playing");
    this.prompt.textContent = t("trial.playing");
    this.video.currentTime = 0;
    this.video.play().catch((error) => {
      this.playing = false;
      this.plays -= 1;
      this.onEvent("play_failed", { reason: String(error) });
      this.prompt.textContent = t(isTouch() ? "trial.play_failed_touch" : "trial.play_failed");
      this.phase("ready");
    });
  }

  // Key press to the first frame on screen (first play only), and frames dropped while playing.
  measurePlayback(pressedAt) {
    const video = this.video;
    this.droppedQuality = () => video.getVideoPlaybackQuality?.().droppedVideoFrames ?? 0;
    this.droppedBefore = this.droppedQuality();
    if (this.plays !== 1 || !video.requestVideoFrameCallback) return;
    video.requestVideoFrameCallback((now, frame) => {
      const shown = frame.presentationTime || now;
      this.playDelayMs = Math.max(0, Math.round((shown - pressedAt) * 10) / 10);
    });
  }

  clipEnded() {
    if (this.ended) return;
    this.playing = false;
    this.droppedFrames = (this.droppedFrames || 0) + this.droppedQuality() - this.droppedBefore;
    this.phase("rating");
    if (!this.ratable) {
      this.ratable = true;
      this.enabledPerf = performance.now();
      this.enabledAt = new Date().toISOString();
    }
    this.widget.setEnabled(true);
    this.rating.classList.remove("disabled");
    // On a small or zoomed screen the scale may be below the fold: bring all of it into view.
    this.rating.scrollIntoView?.({ block: "nearest" });
    if (this.params.scales) this.widget.focus();
    const again = isTouch() ? "trial.replay_touch" : "trial.replay";
    const replay = this.canPlay() ? ` ${t(again)}` : "";
    this.prompt.textContent = `${t("trial.rate_now")} ${this.widget.hint}.${replay}`;
  }

  onKey(event) {
    if (event.repeat || this.ended) return;
    const key = this.params.playback.start_key === "Space" ? " " : "Enter";
    if (event.key === key && this.canPlay()) {
      event.preventDefault();
      this.play(event.timeStamp);
    } else if (this.ratable && !this.answered && !this.playing && this.widget.onKey(event)) {
      event.preventDefault();
    }
  }

  answer(value, scales = null) {
    if (this.ended || !this.ratable || this.playing || this.answered) return;
    this.answered = true;
    this.phase("answered");
    this.end({
      trial_index: this.params.index,
      value,
      ...(scales ? { scales } : {}),
      rt_ms: Math.round((performance.now() - this.enabledPerf) * 10) / 10,
      plays: this.plays,
      play_delay_ms: this.playDelayMs ?? null,
      dropped_frames: this.droppedFrames ?? null,
      shown_at: this.shownAt,
      rating_enabled_at: this.enabledAt,
      responded_at: new Date().toISOString(),
    });
  }

  end(data) {
    if (this.ended) return;
    this.ended = true;
    for (const [target, type, listener] of this.listeners) {
      target.removeEventListener(type, listener);
    }
    this.video.pause();
    this.widget.setEnabled(false);
    this.say("");
    this.clips.release(this.params.clip_url);
    this.resolve(data);
  }
}
