// The participant's page (experiment.html): the one module that acts on import. It reads the
// page config the server embedded, makes the session on the browser's document, window, storage
// and fetch, wires the page's buttons and events to the steps of the session, and starts it.
//
// The modules: session.js (what every step shares), start.js (preview, device, resume, consent,
// questions, calibration, instructions), timeline.js (the trials, by the trial types of trial.js
// and choice.js on cliptrial.js, and the end), recovery.js (a refused answer), tabs.js (one tab,
// and a session gone on elsewhere), withdrawal.js, panel.js (the way back to the panel),
// screens.js, api.js and outbox.js (on retry.js's policy), identity.js and storage.js.

import { useMessages, t } from "./messages.js";
import { checkFresh } from "./participant/tabs.js";
import { Session } from "./session.js";
import { agree, beginTrials, decline, start } from "./start.js";
import { openStorage } from "./participant/storage.js";
import { runTrialAt } from "./timeline.js";
import {
  askWithdraw,
  cancelWithdraw,
  confirmWithdraw,
  onWithdrawKey,
} from "./participant/withdrawal.js";

const config = JSON.parse(document.getElementById("config").textContent);
useMessages(config.messages);
const session = new Session({
  config,
  document,
  window,
  storage: openStorage(window),
  fetch: (...args) => window.fetch(...args),
});
const $ = (id) => document.getElementById(id);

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

const record = (kind) => session.recordEvent(kind);
$("copy-code").addEventListener("click", copyCode);
$("consent-decline").addEventListener("click", () => decline(session));
$("withdraw-open").addEventListener("click", () => askWithdraw(session));
$("withdraw-cancel").addEventListener("click", () => cancelWithdraw(session));
$("withdraw-confirm").addEventListener("click", () => confirmWithdraw(session));
$("consent-agree").addEventListener("click", () => agree(session));
$("instructions-start").addEventListener("click", () => beginTrials(session));
$("interlude-continue").addEventListener("click", () => runTrialAt(session, session.pendingIndex));
document.addEventListener("keydown", onKey);
document.addEventListener("keydown", (event) => onWithdrawKey(session, event));
document.addEventListener("visibilitychange", () => {
  record(document.hidden ? "visibility_hidden" : "visibility_visible");
  checkFresh(session);
});
window.addEventListener("blur", () => record("focus_lost"));
window.addEventListener("focus", () => checkFresh(session));
document.addEventListener("fullscreenchange", () => {
  record(document.fullscreenElement ? "fullscreen_entered" : "fullscreen_exited");
});
window.addEventListener("online", () => session.outbox?.flush());
start(session);
