// What the rating and the choice trial share about playing their clips: the size a clip is
// shown at, and whether the participant may start a play now.

// Clips at the design's physical width once the screen is calibrated, else at their own size.
export function sizeVideo(video, widthPx) {
  Object.assign(video.style, {
    width: widthPx ? `${widthPx}px` : "",
    maxWidth: widthPx ? "none" : "",
    height: widthPx ? "auto" : "",
  });
}

// A trial's clips may be played when they are loaded and not playing, before the answer: the
// first play once the trial is ready, later ones as far as the design's playback allows.
export function mayPlay(trial, playback) {
  if (trial.ended || trial.playing || trial.answered) return false;
  const phase = document.body.dataset.phase;
  if (phase === "loading") return false;
  if (trial.plays === 0) return phase === "ready";
  return playback.replays && trial.plays < playback.max_plays;
}
