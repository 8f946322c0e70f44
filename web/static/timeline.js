// The timeline of the trials: practice → interlude → trials → end. Each trial is run by the trial
// type the page config names (`trial`: a rating or a choice trial, each a plugin built on
// cliptrial.js); its answer goes to the outbox, and the next trial follows (in an adaptive session
// once the server has made it).

import { progressValues, settled } from "./trials/adaptive.js";
import { choiceTrial } from "./trials/choice.js";
import { randomId } from "./participant/identity.js";
import { t } from "./messages.js";
import { leave } from "./participant/panel.js";
import { forgetPlayed, keepPlayed, loadPlayed, playedBefore } from "./trials/plays.js";
import { askQuestions } from "./trials/questions.js";
import { ratingTrial } from "./trials/trial.js";

// The trial types, by the page config's `trial`.
export const PLUGINS = { rating: ratingTrial, choice: choiceTrial };

export function pluginFor(session) {
  const plugin = session.plugins[session.config.trial];
  if (!plugin) throw new Error(`no trial type '${session.config.trial}'`);
  return plugin;
}

function progressText(session, trial) {
  const state = session.state;
  const practice = state.trials.filter((each) => each.practice).length;
  if (trial.practice) return t("progress.practice", { n: trial.index + 1, of: practice });
  if (state.adaptive) return t("progress.trial_at_most", progressValues(trial, state));
  const of = state.trials.length - practice;
  return t("progress.trial", { n: trial.index - practice + 1, of });
}

function clipWidth(session) {
  const measured = session.state.calibration;
  if (!session.config.calibration || !measured) return null;
  return session.config.calibration.clip_width_cm * measured.px_per_cm;
}

// The trial screen's parts for the design's trial type: one clip and a scale, or two clips and
// two answer buttons.
function layout(session, choice) {
  const $ = (id) => session.$(id);
  for (const part of session.document.querySelectorAll("#screen-trial .choice-part")) {
    part.hidden = !choice;
  }
  $("rating").hidden = choice;
  $("clip").classList.remove("off");
  if (choice) $("stage").dataset.presentation = session.config.choice.presentation;
  else delete $("stage").dataset.presentation;
}

// What trial `index` played before this run (plays.js): this browser's record, or the plays the
// server's state reports for its due trial.
function playedOf(session, index) {
  const state = session.state;
  const serverPlays = state.next_index === index ? (state.due_plays ?? 0) : 0;
  return playedBefore(loadPlayed(session.store, state.token), index, serverPlays);
}

// How long a trial's `played` event waits for the trial's answer to carry it to the server.
export const PLAYED_HOLD_MS = 5000;

// A completed play: kept in this browser, and told to the server (with the answer, if it comes
// within PLAYED_HOLD_MS: one request per trial).
function onPlayed(session, record) {
  keepPlayed(session.store, session.state.token, record);
  session.recordEvent("played", { plays: record.plays }, record.trial_index, PLAYED_HOLD_MS);
}

// Run trial `index` (saying `notice` until it is answered), and go on from its answer.
export async function runTrialAt(session, index, notice = "") {
  session.abort?.abort();
  const abort = new AbortController();
  const trials = session.state.trials;
  const config = session.config;
  session.abort = abort;
  session.trial = trials[index];
  session.position = index;
  const plugin = pluginFor(session);
  layout(session, config.trial === "choice");
  session.screens.show("trial");
  session.clips.prefetch(trials.slice(index + 1, index + 3).flatMap(plugin.clipsOf));
  const params = {
    index,
    progress: progressText(session, trials[index]),
    playback: config.playback,
    clip_width_px: clipWidth(session),
    notice,
    played: playedOf(session, index),
    ...plugin.parameters(trials[index], config),
  };
  const data = await plugin.run(session.$("screen-trial"), params, {
    clips: session.clips,
    onEvent: (...event) => session.recordEvent(...event),
    onPlayed: (record) => onPlayed(session, record),
    signal: abort.signal,
  });
  if (!data || session.stopped) return;
  session.position = index + 1;
  const url = `/api/participants/${session.state.token}/responses`;
  session.outbox.push("response", url, { ...data, idempotency_key: randomId() });
  forgetPlayed(session.store, session.state.token); // the answer, in the outbox, says it now
  if (session.state.adaptive) return nextAdaptive(session, abort.signal);
  advance(session, index + 1);
}

// The next trial of an adaptive session exists once this answer is stored: wait for it (unless
// the participant opens "Stop and withdraw" meanwhile: going on from there waits again).
export async function nextAdaptive(session, signal) {
  session.$("prompt").textContent = t("choice.next");
  const fresh = await settled(session, session.api).catch((error) => {
    session.screens.fail(t("error.resume", { message: error.message }));
    return null;
  });
  if (!fresh || session.stopped) return;
  session.state = fresh;
  if (signal.aborted) return;
  if (fresh.completed || fresh.next_index === null) return finish(session);
  advance(session, fresh.next_index);
}

// Before an adaptive session goes on (a reload, a resumed start): the answers still waiting in
// this page's outbox must be stored, and the session read again, for its next trial to exist.
// False when the page must not go on (a refused answer is being dealt with).
export async function settle(session) {
  if (!session.state.adaptive || session.outbox.lastResponseIndex() === null) return true;
  const fresh = await settled(session, session.api);
  if (!fresh) return false;
  session.state = fresh;
  return true;
}

export function advance(session, index) {
  const trials = session.state.trials;
  if (index >= trials.length) return finish(session);
  if (trials[index - 1]?.practice && !trials[index].practice) {
    session.pendingIndex = index;
    return session.screens.show("interlude");
  }
  runTrialAt(session, index);
}

// The server lacks answers this page believes sent (e.g. a browser that keeps no storage was
// reloaded): ask again from the first trial the server needs.
async function answersMissing(session, message) {
  const fresh = await session.api(`/api/participants/${session.state.token}`);
  if (fresh.completed || fresh.next_index === null) return finish(session);
  session.state = fresh;
  const notice = t("refused.missing", { message });
  runTrialAt(session, fresh.next_index, notice);
}

// The end: the last questions, every answer stored, the session completed, and the code shown
// (or the page goes back to the panel).
export async function finish(session) {
  const $ = (id) => session.$(id);
  session.abort?.abort();
  session.trial = null;
  session.position = session.state.trials.length;
  if (!session.state.completed) await askQuestions(session, "after");
  session.screens.show("end");
  $("sending").hidden = false;
  $("completion").hidden = true;
  await session.outbox.release();
  if (session.stopped || session.outbox.refused) return; // answerRefused() has taken over
  let done;
  try {
    done = await session.api(`/api/participants/${session.state.token}/complete`, {
      method: "POST",
    });
  } catch (error) {
    if (error.status !== 409) {
      return session.screens.fail(t("error.finish", { message: error.message }));
    }
    return answersMissing(session, error.message);
  }
  $("completion-code").textContent = done.completion_code ?? "";
  // Held back for review (the design's quality rules): no code to show, no panel to go back to.
  $("code-line").hidden = done.held;
  $("held").hidden = !done.held;
  const toPanel = Boolean(done.redirect_url || done.submit_url);
  $("code-link").hidden = toPanel || done.held;
  $("code-panel").hidden = !toPanel;
  leave(session, done);
  $("sending").hidden = true;
  $("completion").hidden = false;
  session.document.body.dataset.screen = "done";
}
