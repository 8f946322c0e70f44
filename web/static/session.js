// The timeline of a participant's session: consent → instructions (→ calibration) → practice →
// interlude → trials → end. The server holds the schedule; this page only plays it, so a reload
// resumes where it stopped. The page runs on the participant's own design version: it starts with
// the config of the version being served, and switches to the session's version once the
// participant is known (a session started before the design was edited keeps its scale).

import { progressValues, settled } from "./adaptive.js";
import { calibrate } from "./calibration.js";
import { runChoice } from "./choice.js";
import { ClipLoader } from "./clips.js";
import { startHeartbeat } from "./heartbeat.js";
import { deviceClass, isTouch } from "./device.js";
import { t } from "./messages.js";
import { isTransient, Outbox, refusalMessage, retryWait } from "./outbox.js";
import { ask } from "./questions.js";
import { storage } from "./storage.js";
import { runTrial } from "./trial.js";

const $ = (id) => document.getElementById(id);
let config = JSON.parse($("config").textContent);
const store = {
  key: (name) => `perceptlab.${config.slug}.${name}`,
  get: (name) => storage.getItem(store.key(name)),
  set: (name, value) => storage.setItem(store.key(name), value),
  remove: (name) => storage.removeItem(store.key(name)),
};
const urlParams = new URLSearchParams(window.location.search);
// The panel's parameters (e.g. PROLIFIC_PID, STUDY_ID, SESSION_ID) go with the session start.
const panel = Object.fromEntries(
  config.panel_params.filter((name) => urlParams.has(name)).map((n) => [n, urlParams.get(n)]),
);
const session = {
  state: null, // the server's view of the session (GET /api/participants/{token})
  outbox: null,
  trial: null, // the trial on the screen
  position: 0, // the first trial this page has not answered
  abort: null, // stops the running trial
  stopped: false, // for good: another tab took over, or the session went on elsewhere
  tab: randomId(),
};
const clips = new ClipLoader((url, reason, attempt) => {
  recordEvent("clip_failed", { url, reason, attempt });
});

// Screens of a running session, where the participant can stop and withdraw.
const WITHDRAWABLE = new Set(["questions", "instructions", "calibration", "interlude", "trial"]);

function show(screen) {
  for (const section of document.querySelectorAll("main > section")) {
    section.hidden = section.id !== `screen-${screen}`;
  }
  $("withdraw-bar").hidden = !(session.state && !session.stopped && WITHDRAWABLE.has(screen));
  const primary = document.querySelector(`#screen-${screen} button.primary`);
  if (primary) primary.focus();
  document.body.dataset.screen = screen;
}

function fail(message) {
  $("error-text").textContent = message;
  show("error");
}

// This page must not go on: it says why and sends nothing more.
function stop(message) {
  session.stopped = true;
  session.abort?.abort();
  session.outbox?.stop();
  $("status").hidden = true;
  $("stale-text").textContent = message;
  show("stale");
}

// Said to screen readers (a polite live region), not shown.
function announce(text) {
  const region = $("announce");
  region.textContent = "";
  setTimeout(() => {
    region.textContent = text;
  }, 50);
}

function status(text) {
  $("status").textContent = text;
  $("status").hidden = !text;
}

// 128 random bits as hex. (crypto.randomUUID exists only in secure contexts, and a study may be
// served over plain http or framed by an insecure page.)
function randomId() {
  const bytes = crypto.getRandomValues(new Uint8Array(16));
  return Array.from(bytes, (byte) => byte.toString(16).padStart(2, "0")).join("");
}

// A random value kept in this browser (made on first use).
function kept(name) {
  let value = storage.getItem(name);
  if (!value) {
    value = randomId();
    storage.setItem(name, value);
  }
  return value;
}

// The browser's own id; the server derives a panel participant's id from the panel's parameter.
const browserId = () => kept("perceptlab.client");
// Only the browser holding this secret can resume its session through a new start.
const resumeSecret = () => kept("perceptlab.resume");

// The panel's participant id when there is one, else the browser's id.
function clientId() {
  if (config.id_param && panel[config.id_param]) return panel[config.id_param];
  return browserId();
}

// JSON from the API. What may succeed later (no connection, 5xx, a busy server's 503 with
// Retry-After) is retried, saying so on the page; a refusal throws an error with its status.
async function api(path, options = {}) {
  for (let backoff = 500; ; backoff = Math.min(backoff * 2, 8000)) {
    let reply = null;
    try {
      reply = await fetch(path, { headers: { "Content-Type": "application/json" }, ...options });
    } catch {
      // no connection: wait and try again
    }
    if (reply?.ok) {
      status("");
      return reply.status === 204 ? null : reply.json();
    }
    if (reply && !isTransient(reply.status)) {
      const error = new Error(await refusalMessage(reply));
      error.status = reply.status;
      throw error;
    }
    const [wait] = retryWait(reply, backoff);
    const seconds = Math.ceil(wait / 1000);
    status(t("status.retrying", { seconds }));
    await new Promise((resolve) => setTimeout(resolve, wait));
  }
}

// The outbox's state on the page: its size for anyone watching, and a line when it cannot send.
function outboxChanged({ size, failures, waiting, refused }) {
  document.body.dataset.outbox = String(size);
  const responses = session.outbox?.items.filter((item) => item.kind === "response").length ?? 0;
  if (responses < (session.unsentResponses ?? 0)) announce(t("trial.answer_stored"));
  session.unsentResponses = responses;
  if (refused || session.stopped) return;
  const stuck = failures >= 2 || waiting >= 2000; // not for one quick retry
  status(
    stuck
      ? t("status.kept")
      : "",
  );
}

// The session as the server has it, on the version it started on.
async function useState(state) {
  session.state = state;
  store.set(`token.${clientId()}`, state.token);
  if (state.version !== config.version) {
    applyConfig(await api(`/api/participants/${state.token}/config`));
  }
  if (!session.outbox) {
    session.outbox = new Outbox(store.key(`outbox.${state.token}`), {
      onChange: outboxChanged,
      onRefused: answerRefused,
    });
    session.position = nextIndex(state) ?? state.trials.length;
    claimTab(state.token);
    const over = () => session.stopped || ["done", "end"].includes(document.body.dataset.screen);
    startHeartbeat(state.token, over);
  }
  session.outbox.flush();
}

// The settings and texts of another version than the one the page was rendered with.
function applyConfig(next) {
  config = next;
  const texts = next.texts;
  document.title = texts.title;
  for (const heading of document.querySelectorAll(".study-title")) {
    heading.textContent = texts.title;
  }
  // The *_html texts are the server's Markdown rendering, with any HTML in the design escaped.
  $("consent-text").innerHTML = texts.consent_html;
  $("instructions-text").innerHTML = texts.instructions_html;
  $("keys-text").innerHTML = texts.keys_html;
  $("end-text").innerHTML = texts.end_html;
  $("preview-text").textContent = texts.description;
  for (const video of [$("clip"), $("clip-2")]) {
    Object.assign(video, { width: next.clip_width, height: next.clip_height });
  }
}

// One tab runs a session: a tab that opens it (in this browser) stops the tab that had it, which
// would otherwise answer trials twice and overwrite the outbox they share.
function claimTab(token) {
  const key = store.key(`tab.${token}`);
  storage.setItem(key, session.tab);
  window.addEventListener("storage", (event) => {
    if (event.key !== key || !event.newValue || event.newValue === session.tab) return;
    if (session.stopped || document.body.dataset.screen === "done") return;
    stop(t("stale.other_tab"));
  });
}

// The session went on without this page: another browser answered, or completed it.
async function checkFresh() {
  if (!session.state || session.stopped || document.hidden) return;
  const screen = document.body.dataset.screen;
  if (screen === "done" || screen === "end" || session.settling) return;
  let fresh;
  try {
    const reply = await fetch(`/api/participants/${session.state.token}`);
    if (!reply.ok) return; // a refusal shows when this page next sends an answer
    fresh = await reply.json();
  } catch {
    return; // unreachable: the outbox will say so
  }
  // While the request was out, this page may have sent its last answer and be finishing, or
  // be waiting for an adaptive session's next trial: then the server is ahead because of it.
  const now = document.body.dataset.screen;
  if (session.stopped || session.settling || now === "done" || now === "end") return;
  const ownLast = fresh.next_index === null && session.position >= session.state.trials.length;
  if (fresh.completed || (!ownLast && (fresh.next_index ?? Infinity) > session.position)) {
    wentOn(fresh);
  }
}

// The session went on elsewhere: what waits in this page's outbox answers trials that are answered
// there, so it is kept aside (a reload then resumes from the server's state), and the page stops.
function wentOn(fresh) {
  session.outbox.setAside(() => true);
  if (fresh.completed) {
    return stop(t("stale.completed_elsewhere"));
  }
  const where = t(fresh.next_index === null ? "stale.all_answered" : "stale.further");
  stop(t("stale.went_on", { where }));
}

function recordEvent(kind, detail = {}, trialIndex = session.trial?.index ?? null) {
  if (!session.state || session.stopped) return;
  const body = {
    kind,
    detail,
    trial_index: trialIndex,
    client_time: new Date().toISOString(),
  };
  session.outbox.push("event", `/api/participants/${session.state.token}/events`, body);
}

// The first trial still to do: what the server has, plus what waits in the outbox.
function nextIndex(state = session.state) {
  const pending = session.outbox?.lastResponseIndex() ?? null;
  if (pending === null) return state.completed ? null : state.next_index;
  const after = pending + 1;
  return after < state.trials.length ? after : null;
}

async function start() {
  if (config.preview && panel[config.preview.param] === config.preview.value) {
    return show("preview"); // the panel's task is not accepted yet: describe it, start nothing
  }
  if (!config.devices.includes(deviceClass())) return deviceLeftOut();
  if (isTouch()) $("keys-text").textContent = touchKeys();
  const token = store.get(`token.${clientId()}`);
  if (token) {
    try {
      await useState(await api(`/api/participants/${token}`));
      return resume();
    } catch (error) {
      if (error.status !== 404) return fail(t("error.resume", { message: error.message }));
      store.remove(`token.${clientId()}`);
    }
  }
  // The texts are in the page (the embedded config holds the rest): no consent text, no consent.
  show($("consent-text").textContent.trim() ? "consent" : "instructions");
}

async function resume() {
  if (!(await settle())) return;
  const index = nextIndex();
  if (index === null) return finish();
  if (config.calibration && !session.state.calibration) return calibrateScreen();
  await askQuestions("before");
  recordEvent("resumed", { at_trial: index });
  runTrialAt(index);
}

// Start the session (or resume the one this client has: it may be on an older version).
async function agree() {
  $("consent-agree").disabled = true;
  try {
    await useState(
      await api(`/api/e/${config.slug}/participants`, {
        method: "POST",
        body: JSON.stringify({
          client_id: browserId(),
          panel,
          resume_secret: resumeSecret(),
          pilot: urlParams.has("pilot"),
          device_class: deviceClass(),
        }),
      }),
    );
  } catch (error) {
    $("consent-agree").disabled = false;
    if (error.status === 403) {
      $("closed-text").textContent = error.message;
      return show("closed");
    }
    return fail(t("error.start", { message: error.message }));
  }
  if (!(await settle())) return;
  if (nextIndex() === null) return finish();
  if (config.calibration && !session.state.calibration) return calibrateScreen();
  await toInstructions();
}

// The questionnaire items of one moment ("before" the instructions, "after" the last trial)
// that this session has not answered yet (a reload asks only the rest).
async function askQuestions(when) {
  const items = (config.questions || []).filter((question) => question.when === when);
  if (!items.length) return;
  const url = `/api/participants/${session.state.token}/answers`;
  const { answered } = await api(url);
  const due = items.filter((question) => !answered.includes(question.name));
  if (!due.length) return;
  show("questions");
  await ask($("questions-form"), due, (answers) =>
    api(url, { method: "POST", body: JSON.stringify({ answers }) }),
  );
}

async function toInstructions() {
  await askQuestions("before");
  show("instructions");
}

async function calibrateScreen() {
  show("calibration");
  const body = await calibrate($("screen-calibration"));
  try {
    await api(`/api/participants/${session.state.token}/calibration`, {
      method: "POST",
      body: JSON.stringify(body),
    });
  } catch (error) {
    return fail(t("error.calibration", { message: error.message }));
  }
  session.state.calibration = body;
  await toInstructions();
}

async function beginTrials() {
  if (!session.state) {
    await agree(); // a design without consent starts the session here
    if (document.body.dataset.screen !== "instructions") return;
  }
  const index = nextIndex();
  if (index === null) return finish();
  runTrialAt(index);
}

function progressText(trial) {
  const trials = session.state.trials;
  const practice = trials.filter((t) => t.practice).length;
  if (trial.practice) return t("progress.practice", { n: trial.index + 1, of: practice });
  const state = session.state;
  if (state.adaptive) return t("progress.trial_at_most", progressValues(trial, state));
  return t("progress.trial", { n: trial.index - practice + 1, of: trials.length - practice });
}

function clipWidth() {
  const measured = session.state.calibration;
  if (!config.calibration || !measured) return null;
  return config.calibration.clip_width_cm * measured.px_per_cm;
}

// A trial's clips: a choice trial's two, in the order shown, or a rating trial's one.
const clipsOf = (trial) => trial.clip_urls ?? [trial.clip_url];

// The trial screen's parts for the design's trial type: one clip and a scale, or two clips and
// two answer buttons.
function layout(choice) {
  for (const part of document.querySelectorAll("#screen-trial .choice-part")) {
    part.hidden = !choice;
  }
  $("rating").hidden = choice;
  $("clip").classList.remove("off");
  if (choice) $("stage").dataset.presentation = config.choice.presentation;
  else delete $("stage").dataset.presentation;
}

async function runTrialAt(index, notice = "") {
  session.abort?.abort();
  const abort = new AbortController();
  const trials = session.state.trials;
  session.abort = abort;
  session.trial = trials[index];
  session.position = index;
  const choice = config.trial === "choice";
  layout(choice);
  show("trial");
  clips.prefetch(trials.slice(index + 1, index + 3).flatMap(clipsOf));
  const params = {
    index,
    progress: progressText(trials[index]),
    playback: config.playback,
    clip_width_px: clipWidth(),
    notice,
    ...(choice
      ? { clip_urls: clipsOf(trials[index]), choice: config.choice }
      : { clip_url: trials[index].clip_url, scale: config.scale, scales: config.scales ?? null }),
  };
  const run = choice ? runChoice : runTrial;
  const data = await run($("screen-trial"), params, {
    clips,
    onEvent: recordEvent,
    signal: abort.signal,
  });
  if (!data || session.stopped) return;
  session.position = index + 1;
  const url = `/api/participants/${session.state.token}/responses`;
  session.outbox.push("response", url, { ...data, idempotency_key: randomId() });
  if (session.state.adaptive) return nextAdaptive(abort.signal);
  advance(index + 1);
}

// The next trial of an adaptive session exists once this answer is stored: wait for it (unless
// the participant opens "Stop and withdraw" meanwhile: going on from there waits again).
async function nextAdaptive(signal) {
  $("prompt").textContent = t("choice.next");
  const fresh = await settled(session, api).catch((error) => {
    fail(t("error.resume", { message: error.message }));
    return null;
  });
  if (!fresh || session.stopped) return;
  session.state = fresh;
  if (signal.aborted) return;
  if (fresh.completed || fresh.next_index === null) return finish();
  advance(fresh.next_index);
}

// Before an adaptive session goes on (a reload, a resumed start): the answers still waiting in
// this page's outbox must be stored, and the session read again, for its next trial to exist.
// False when the page must not go on (a refused answer is being dealt with).
async function settle() {
  if (!session.state.adaptive || session.outbox.lastResponseIndex() === null) return true;
  const fresh = await settled(session, api);
  if (!fresh) return false;
  session.state = fresh;
  return true;
}

function advance(index) {
  const trials = session.state.trials;
  if (index >= trials.length) return finish();
  if (trials[index - 1]?.practice && !trials[index].practice) {
    session.pendingIndex = index;
    return show("interlude");
  }
  runTrialAt(index);
}

// The server refused an answer. If the session went on elsewhere (another window answered this
// trial, or completed the session), this page stops. Otherwise the answer itself was refused:
// it and the answers after it are kept aside (and reported), and the page asks the first trial
// the server still needs again, saying why, on the session's own version.
async function answerRefused({ item, status: code, message }) {
  if (session.stopped) return;
  session.abort?.abort();
  const token = session.state.token;
  let fresh;
  try {
    fresh = await api(`/api/participants/${token}`);
  } catch (error) {
    if (error.status === 404) return stop(t("stale.gone"));
    return fail(t("error.unreadable", { message }));
  }
  if (fresh.completed || fresh.next_index === null || fresh.next_index > item.body.trial_index) {
    return wentOn(fresh);
  }
  const due = fresh.next_index;
  const kept = session.outbox.setAside((queued) => {
    return queued.kind === "response" && queued.body.trial_index >= due;
  });
  session.state = fresh;
  applyConfig(await api(`/api/participants/${token}/config`));
  const refused = {
    status: code,
    message: message.slice(0, 500),
    value: item.body.value,
    set_aside: kept.slice(0, 50).map((queued) => queued.body.trial_index),
  };
  recordEvent("answer_refused", refused, item.body.trial_index);
  const which = t(due === item.body.trial_index ? "refused.this" : "refused.earlier");
  runTrialAt(due, t("refused.again", { which, message }));
}

// The server lacks answers this page believes sent (e.g. a browser that keeps no storage was
// reloaded): ask again from the first trial the server needs.
async function answersMissing(message) {
  const fresh = await api(`/api/participants/${session.state.token}`);
  if (fresh.completed || fresh.next_index === null) return finish();
  session.state = fresh;
  const notice = t("refused.missing", { message });
  runTrialAt(fresh.next_index, notice);
}

async function finish() {
  session.abort?.abort();
  session.trial = null;
  session.position = session.state.trials.length;
  if (!session.state.completed) await askQuestions("after");
  show("end");
  $("sending").hidden = false;
  $("completion").hidden = true;
  await session.outbox.flush();
  if (session.stopped || session.outbox.refused) return; // answerRefused() has taken over
  let done;
  try {
    done = await api(`/api/participants/${session.state.token}/complete`, { method: "POST" });
  } catch (error) {
    if (error.status !== 409) return fail(t("error.finish", { message: error.message }));
    return answersMissing(error.message);
  }
  $("completion-code").textContent = done.completion_code;
  const toPanel = Boolean(done.redirect_url || done.submit_url);
  $("code-link").hidden = toPanel;
  $("code-panel").hidden = !toPanel;
  leave(done);
  $("sending").hidden = true;
  $("completion").hidden = false;
  document.body.dataset.screen = "done";
}

// Back to the panel: a redirect (Prolific, custom) or the ExternalQuestion form POST.
function leave(done) {
  if (done.redirect_url) {
    window.location.assign(done.redirect_url);
  } else if (done.submit_url) {
    const form = document.createElement("form");
    form.method = "POST";
    form.action = done.submit_url;
    for (const [name, value] of Object.entries(done.submit_fields)) {
      const input = document.createElement("input");
      Object.assign(input, { type: "hidden", name, value });
      form.append(input);
    }
    document.body.append(form);
    form.submit();
  }
}

// Enter (or Space) on a page with a primary button presses it, wherever the focus is. (A trial
// and the calibration handle their own keys.)
function onKey(event) {
  const screen = document.body.dataset.screen;
  if (event.repeat || screen === "trial" || screen === "questions") return; // they have their own
  const primary = document.querySelector(`#screen-${screen} button.primary`);
  const onButton = event.target instanceof HTMLButtonElement;
  if (primary && !onButton && (event.key === "Enter" || event.key === " ")) {
    event.preventDefault();
    primary.click();
  }
}

// The panel's way back for someone who declines or withdraws (Prolific's no-consent code when the
// design has one: the page then goes back to Prolific with it).
function panelReturn(screen, declined) {
  const line = document.querySelector(`#screen-${screen} .panel-return`);
  const code = config.no_consent_code;
  if (declined && config.recruitment === "prolific" && code) {
    line.textContent = t("return.prolific_code");
    line.hidden = false;
    window.location.assign(
      `https://app.prolific.com/submissions/complete?cc=${encodeURIComponent(code)}`,
    );
    return;
  }
  if (config.recruitment !== "link") {
    line.textContent = t(`return.${config.recruitment}`);
    line.hidden = false;
  }
}

// A device the design leaves out: say so, and have the visit counted (its device and the
// reason, nobody's id). Nothing is started.
async function deviceLeftOut() {
  const wanted = config.devices.map((kind) => t(`device.${kind}`)).join(t("device.or"));
  $("device-text").textContent = t("device.body", { wanted });
  show("device");
  try {
    await fetch(`/api/e/${config.slug}/device-refusals`, {
      method: "POST",
      headers: { "Content-Type": "application/json" },
      body: JSON.stringify({ device_class: deviceClass() }),
    });
  } catch {
    // not counted: the page has said what it must
  }
}

// How a trial is played and answered, with a finger.
function touchKeys() {
  const practice = config.practice_trials;
  const first = practice ? `${t("keys.practice", { count: practice })} ` : "";
  const auto = !config.playback.self_initiated;
  if (config.trial === "choice") {
    return `${first}${t(auto ? "keys.touch_choice_auto" : "keys.touch_choice_play")}`;
  }
  const play = auto ? t("keys.auto_play") : t("keys.touch_play");
  const rate = config.scales
    ? t("keys.touch_scales")
    : config.scale.type === "likert"
      ? t("keys.touch_likert")
      : t("keys.touch_slider");
  return `${first}${play} ${rate}`;
}

// "I do not agree": nothing was started, nothing is stored.
function decline() {
  show("declined");
  panelReturn("declined", true);
}

// "Stop and withdraw" asks first; the trial on the screen stops meanwhile, and starts again
// from its beginning if the participant goes on.
function askWithdraw() {
  session.withdrawFrom = document.body.dataset.screen;
  session.abort?.abort();
  show("withdraw");
}

function cancelWithdraw() {
  const back = session.withdrawFrom;
  if (back === "trial" && session.state.adaptive && !session.state.trials[session.position]) {
    show("trial"); // an adaptive session's next trial did not exist yet
    session.abort = new AbortController();
    return nextAdaptive(session.abort.signal);
  }
  if (back === "trial") return runTrialAt(session.position);
  show(back);
}

async function confirmWithdraw() {
  $("withdraw-confirm").disabled = true;
  const token = session.state.token;
  const deletes = config.withdrawal === "delete";
  if (deletes) {
    // Nothing more is sent: what waits in the outbox would be deleted anyway.
    session.outbox.stop();
    storage.removeItem(store.key(`outbox.${token}`));
    storage.removeItem(store.key(`outbox.${token}.refused`));
  } else {
    await session.outbox.flush(); // the answers given so far are kept: send them first
    session.outbox.stop();
  }
  let done;
  try {
    done = await api(`/api/participants/${token}/withdraw`, { method: "POST" });
  } catch (error) {
    $("withdraw-confirm").disabled = false;
    return fail(t("withdrawn.failed", { message: error.message }));
  }
  session.stopped = true;
  store.remove(`token.${clientId()}`);
  $("withdrawn-text").textContent = t(done.deleted ? "withdrawn.deleted" : "withdrawn.kept");
  show("withdrawn");
  panelReturn("withdrawn", false);
}

// The code onto the clipboard (where the browser allows it), else selected for the person to copy.
async function copyCode() {
  const code = $("completion-code");
  try {
    await navigator.clipboard.writeText(code.textContent);
    $("copied").textContent = t("end.copied");
  } catch {
    const range = document.createRange();
    range.selectNodeContents(code);
    window.getSelection().removeAllRanges();
    window.getSelection().addRange(range);
  }
}

function setUp() {
  $("copy-code").addEventListener("click", copyCode);
  $("consent-decline").addEventListener("click", decline);
  $("withdraw-open").addEventListener("click", askWithdraw);
  $("withdraw-cancel").addEventListener("click", cancelWithdraw);
  $("withdraw-confirm").addEventListener("click", confirmWithdraw);
  $("consent-agree").addEventListener("click", agree);
  $("instructions-start").addEventListener("click", beginTrials);
  $("interlude-continue").addEventListener("click", () => runTrialAt(session.pendingIndex));
  document.addEventListener("keydown", onKey);
  document.addEventListener("visibilitychange", () => {
    recordEvent(document.hidden ? "visibility_hidden" : "visibility_visible");
    checkFresh();
  });
  window.addEventListener("blur", () => recordEvent("focus_lost"));
  window.addEventListener("focus", checkFresh);
  document.addEventListener("fullscreenchange", () => {
    recordEvent(document.fullscreenElement ? "fullscreen_entered" : "fullscreen_exited");
  });
  window.addEventListener("online", () => session.outbox?.flush());
  start();
}

setUp();
