// One trial of the "choose-clip" type (two-alternative forced choice): both clips are fetched
// whole, then played one after the other with a blank gap between them (or side by side,
// together), and the participant says which one: the first or the second. Like trial.js it
// declares its parameters and the data it records, and `runChoice` resolves once, with that
// data, when the participant has answered. What it shares with the rating trial (loading,
// playing, timing, ending) is the clip trial's (cliptrial.js).

import { ClipTrial, clipTrialType } from "./cliptrial.js";
import { t } from "../messages.js";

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
    played: "what the pair played before this run of the trial (plays.js), or null",
  },
  // The same recorded fields as a rating trial (the session adds the idempotency key).
  data: {
    trial_index: "the trial's index",
    value: "the position chosen: 1 (the clip shown first) or 2 (the clip shown second)",
    rt_ms: "from the moment answering first opened (the second clip ended) to the answer",
    plays: "how often the pair was played",
    play_delay_ms: "key press to the first clip's first frame on screen, first play",
    dropped_frames: "frames the browser dropped while playing both clips (null if unknown)",
    shown_at: "when both clips were ready to play (ISO-8601)",
    rating_enabled_at: "when answering opened",
    responded_at: "when the answer was given",
  },
};

// The answer keys: the digit of the position, or F / J (the home row's index fingers).
const ANSWER_KEYS = { 1: 1, f: 1, 2: 2, j: 2 };

class ChoiceTrial extends ClipTrial {
  constructor(display, params, options, resolve) {
    const parts = { texts: "choice", videos: ["clip", "clip-2"], urls: params.clip_urls };
    super(display, params, options, resolve, parts);
    this.stage = this.el("stage");
    this.labels = [this.el("clip-label-1"), this.el("clip-label-2")];
    this.buttons = [this.el("choose-1"), this.el("choose-2")];
    this.answerBox = this.el("choice");
    this.sideBySide = params.choice.presentation === "side_by_side";
    this.stage.dataset.presentation = params.choice.presentation;
    this.el("choice-question").textContent = params.choice.question;
    this.show([]);
    this.setAnswerable(false);
    this.listen([
      [this.stage, "click", (event) => this.play(event.timeStamp)],
      ...this.buttons.map((button, at) => [button, "click", () => this.finish(at + 1)]),
    ]);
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

  // The picture to click before a play (and for a replay): the first clip's first frame, without
  // its label, as no clip is playing yet; side by side, both clips' first frames. Never a black
  // box to click.
  showStill() {
    if (this.sideBySide) return this.show([]);
    this.videos[0].currentTime = 0;
    this.show([1]);
    this.labels[0].classList.add("off");
  }

  ready() {
    this.showStill();
  }

  setAnswerable(open) {
    for (const button of this.buttons) button.disabled = !open;
    this.answerBox.classList.toggle("disabled", !open);
  }

  async play(pressedAt = performance.now()) {
    if (!this.canPlay()) return;
    this.playing = true;
    this.plays += 1;
    this.setAnswerable(false);
    this.phase("playing");
    this.beginPlay(pressedAt);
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
      this.showStill();
      this.onEvent("play_failed", { reason: String(error) });
      this.prompt.textContent = t(this.touch() ? "choice.play_failed_touch" : "choice.play_failed");
      this.phase(this.open ? "answering" : "ready");
      if (this.open) this.setAnswerable(true);
      return;
    }
    if (this.ended) return;
    this.played();
    this.openAnswer();
  }

  // Both clips have played: answering opens.
  openAnswer() {
    // The last clip's end is not left on the screen while choosing: the still if the pair may
    // be played again, else nothing.
    if (this.canPlay()) this.showStill();
    else this.show([]);
    this.phase("answering");
    this.setAnswerable(true);
    this.answerBox.scrollIntoView?.({ block: "nearest" });
    const how = this.touch() ? t("choice.answer_touch") : t("choice.answer_keys");
    const again = this.touch() ? "choice.replay_touch" : "choice.replay";
    const replay = this.canPlay() ? ` ${t(again)}` : "";
    this.prompt.textContent = `${how}${replay}`;
  }

  onKey(event) {
    if (event.repeat || this.ended || event.ctrlKey || event.metaKey || event.altKey) return;
    const position = ANSWER_KEYS[event.key.toLowerCase()];
    if (this.isStartKey(event) && this.canPlay()) {
      event.preventDefault();
      this.play(event.timeStamp);
    } else if (position && this.open && !this.playing && !this.answered) {
      event.preventDefault();
      this.finish(position);
    }
  }

  close() {
    this.setAnswerable(false);
  }
}

// Plays `video` from its start; resolves when it has ended, rejects if it cannot start.
function playToEnd(video) {
  return new Promise((resolve, reject) => {
    video.addEventListener("ended", () => resolve(), { once: true });
    video.currentTime = 0;
    video.play().catch(reject);
  });
}

export const choiceTrial = clipTrialType(info, ChoiceTrial, {
  parameters: (trial, config) => ({ clip_urls: trial.clip_urls, choice: config.choice }),
  clipsOf: (trial) => trial.clip_urls,
});

// Resolves to the trial's data once answered, or to null if `signal` aborts it first.
export const runChoice = choiceTrial.run;
