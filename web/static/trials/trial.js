// One trial of the "rate-clip" type: the clip is fetched whole, played (on a key press or a click
// when the design says so, replayed as far as it allows), then rated. Like a jsPsych plugin, the
// type declares its parameters and the data it records, and `runTrial` resolves once, with that
// data, when the participant has answered (jsPsych's finishTrial). What it shares with the choice
// trial (loading, playing, timing, ending) is the clip trial's (cliptrial.js).

import { ClipTrial, clipTrialType } from "./cliptrial.js";
import { t } from "../messages.js";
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
    played: "what the clip played before this run of the trial (plays.js), or null",
  },
  // What the trial resolves to: the response body, except its idempotency key (the session adds
  // it, once per answer, so every retry of the answer carries the same key).
  data: {
    trial_index: "the trial's index",
    value: "the rating, on the design's scale (the first scale's with several)",
    scales: "with several scales: {name: rating} for each (absent with one scale)",
    rt_ms: "from the moment the rating first opened (the clip ended) to the answer",
    plays: "how often the clip was played",
    play_delay_ms: "key press to the clip's first frame on screen, first play (null if unknown)",
    dropped_frames: "frames the browser dropped while playing (null if unknown)",
    shown_at: "when the clip was ready to play (ISO-8601)",
    rating_enabled_at: "when the rating opened",
    responded_at: "when the answer was given",
  },
};

class RatingTrial extends ClipTrial {
  constructor(display, params, options, resolve) {
    const parts = { texts: "trial", videos: ["clip"], urls: [params.clip_url] };
    super(display, params, options, resolve, parts);
    this.video = this.videos[0];
    this.rating = this.el("rating");
    const say = (text) => this.say(text);
    const question = this.el("question");
    question.hidden = Boolean(params.scales);
    if (params.scales) {
      // Each scale names its own group; the value sent is the first scale's.
      question.textContent = "";
      const onAnswer = (values) => this.finish(values[params.scales[0].name], { scales: values });
      this.widget = buildScales(this.el("rating-widget"), params.scales, onAnswer, say);
    } else {
      question.textContent = params.scale.question;
      const build = params.scale.type === "likert" ? buildLikert : buildSlider;
      const onAnswer = (value) => this.finish(value);
      this.widget = build(this.el("rating-widget"), params.scale, onAnswer, "question", say);
    }
    this.widget.setEnabled(false);
    this.widget.reset();
    this.rating.classList.add("disabled");
    this.listen([
      [this.video, "ended", () => this.clipEnded()],
      [this.video, "click", (event) => this.play(event.timeStamp)],
    ]);
  }

  play(pressedAt = performance.now()) {
    if (!this.canPlay()) return;
    this.playing = true;
    this.plays += 1;
    this.beginPlay(pressedAt);
    this.phase("playing");
    this.prompt.textContent = t("trial.playing");
    this.video.currentTime = 0;
    this.video.play().catch((error) => {
      this.playing = false;
      this.plays -= 1;
      this.onEvent("play_failed", { reason: String(error) });
      this.prompt.textContent = t(this.touch() ? "trial.play_failed_touch" : "trial.play_failed");
      this.phase("ready");
    });
  }

  clipEnded() {
    if (this.ended) return;
    this.played();
    this.openAnswer();
  }

  openAnswer() {
    this.phase("rating");
    this.widget.setEnabled(true);
    this.rating.classList.remove("disabled");
    // On a small or zoomed screen the scale may be below the fold: bring all of it into view.
    this.rating.scrollIntoView?.({ block: "nearest" });
    if (this.params.scales) this.widget.focus();
    const again = this.touch() ? "trial.replay_touch" : "trial.replay";
    const replay = this.canPlay() ? ` ${t(again)}` : "";
    this.prompt.textContent = `${t("trial.rate_now")} ${this.widget.hint}.${replay}`;
  }

  onKey(event) {
    if (event.repeat || this.ended) return;
    if (this.isStartKey(event) && this.canPlay()) {
      event.preventDefault();
      this.play(event.timeStamp);
    } else if (this.open && !this.answered && !this.playing && this.widget.onKey(event)) {
      event.preventDefault();
    }
  }

  close() {
    this.widget.setEnabled(false);
  }
}

export const ratingTrial = clipTrialType(info, RatingTrial, {
  parameters: (trial, config) => ({
    clip_url: trial.clip_url,
    scale: config.scale,
    scales: config.scales ?? null,
  }),
  clipsOf: (trial) => [trial.clip_url],
});

// Resolves to the trial's data once answered, or to null if `signal` aborts it first.
export const runTrial = ratingTrial.run;
