// What the trial on the screen has played, kept past it. A trial is stopped and run again when
// the participant opens "Stop and withdraw" and goes on, and after a reload: its clips must not
// play again where the design allows no replay, and its answer must say how often they played.
// So every completed play is kept in the browser's storage (and told to the server as a
// `played` event, which the session's state gives back as `due_plays`), and a trial run again
// opens its answer at once, as it was.

// The key of the session's one record: only the trial due can have played unanswered.
const KEY = (token) => `played.${token}`;

// The record a trial keeps when its clips have played once more: what its answer reports.
export function playRecord(trial) {
  return {
    trial_index: trial.params.index,
    plays: trial.plays,
    shown_at: trial.shownAt,
    rating_enabled_at: trial.enabledAt,
    play_delay_ms: trial.playDelayMs ?? null,
    dropped_frames: trial.droppedFrames ?? null,
  };
}

// What trial `index` played before: this browser's record of it, with the plays the server
// knows of (`serverPlays`, from the page's events) when they are more; null if it never played.
export function playedBefore(local, index, serverPlays = 0) {
  const mine = local?.trial_index === index ? local : null;
  const plays = Math.max(mine?.plays ?? 0, serverPlays);
  if (plays === 0) return null;
  const known = { shown_at: null, rating_enabled_at: null, play_delay_ms: null };
  return { ...known, dropped_frames: null, ...mine, trial_index: index, plays };
}

// The session's record (of `store`, the study's part of the storage), or null.
export function loadPlayed(store, token) {
  try {
    return JSON.parse(store.get(KEY(token)) ?? "null");
  } catch {
    return null; // written by something else: as if nothing played
  }
}

export function keepPlayed(store, token, record) {
  store.set(KEY(token), JSON.stringify(record));
}

export function forgetPlayed(store, token) {
  store.remove(KEY(token));
}

// How long ago answering opened, in ms, from the record's time (0 when it is not known): an
// answer after a reload is timed from the one play, not from the page's new start.
export function sinceOpened(record, now = Date.now()) {
  const opened = Date.parse(record?.rating_enabled_at ?? "");
  return Number.isFinite(opened) ? Math.max(0, now - opened) : 0;
}
