// "Stop and withdraw": the participant is asked first; the trial on the screen stops meanwhile,
// and runs again if they go on ("No, go on", or Escape), its clips not played again once they
// have (plays.js). Withdrawing deletes the session's answers or keeps them, as the design says,
// and shows the panel's way back.

import { t } from "../messages.js";
import { panelReturn } from "./panel.js";
import { forgetPlayed } from "../trials/plays.js";
import { nextAdaptive, runTrialAt } from "../timeline.js";

export function askWithdraw(session) {
  session.withdrawFrom = session.screen;
  session.abort?.abort();
  session.screens.show("withdraw");
}

// Escape answers the dialog as its safe choice does: go on (not once withdrawing is under way).
export function onWithdrawKey(session, event) {
  if (event.key !== "Escape" || session.screen !== "withdraw") return;
  if (session.$("withdraw-confirm").disabled) return;
  event.preventDefault();
  cancelWithdraw(session);
}

// Going on: the focus returns to the screen's primary button (screens.js), or, on a screen
// without one (a trial), to the page itself, as the trial had it: its keys are the page's, and
// a focused button would take Space, the start key, as a press.
export function cancelWithdraw(session) {
  const going = goBack(session);
  const primary = session.document.querySelector(`#screen-${session.screen} button.primary`);
  if (!primary) session.document.activeElement?.blur?.();
  return going;
}

function goBack(session) {
  const back = session.withdrawFrom;
  const state = session.state;
  if (back === "trial" && state.adaptive && !state.trials[session.position]) {
    session.screens.show("trial"); // an adaptive session's next trial did not exist yet
    session.abort = new AbortController();
    return nextAdaptive(session, session.abort.signal);
  }
  if (back === "trial") return runTrialAt(session, session.position);
  session.screens.show(back);
}

export async function confirmWithdraw(session) {
  const button = session.$("withdraw-confirm");
  button.disabled = true;
  const token = session.state.token;
  if (session.config.withdrawal === "delete") {
    // Nothing more is sent: what waits in the outbox would be deleted anyway.
    session.outbox.stop();
    session.storage.removeItem(session.store.key(`outbox.${token}`));
    session.storage.removeItem(session.store.key(`outbox.${token}.refused`));
  } else {
    await session.outbox.release(); // the answers given so far are kept: send them first
    session.outbox.stop();
  }
  let done;
  try {
    done = await session.api(`/api/participants/${token}/withdraw`, { method: "POST" });
  } catch (error) {
    button.disabled = false;
    return session.screens.fail(t("withdrawn.failed", { message: error.message }));
  }
  session.stopped = true;
  session.store.remove(`token.${session.clientId()}`);
  forgetPlayed(session.store, token);
  const text = t(done.deleted ? "withdrawn.deleted" : "withdrawn.kept");
  session.$("withdrawn-text").textContent = text;
  session.screens.show("withdrawn");
  panelReturn(session, "withdrawn", false);
}
