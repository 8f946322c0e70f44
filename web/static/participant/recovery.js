// An answer the server refused (the outbox's `onRefused`). If the session went on elsewhere
// (another window answered this trial, or completed the session), this page stops. Otherwise the
// answer itself was refused: it and the answers after it are kept aside (and reported), and the
// page asks the first trial the server still needs again, saying why, on the session's own
// version.

import { t } from "../messages.js";
import { wentOn } from "./tabs.js";
import { runTrialAt } from "../timeline.js";

export async function answerRefused(session, { item, status: code, message }) {
  if (session.stopped) return;
  session.abort?.abort();
  const token = session.state.token;
  let fresh;
  try {
    fresh = await session.api(`/api/participants/${token}`);
  } catch (error) {
    if (error.status === 404) return session.screens.stop(t("stale.gone"));
    return session.screens.fail(t("error.unreadable", { message }));
  }
  if (fresh.completed || fresh.next_index === null || fresh.next_index > item.body.trial_index) {
    return wentOn(session, fresh);
  }
  const due = fresh.next_index;
  const kept = session.outbox.setAside((queued) => {
    return queued.kind === "response" && queued.body.trial_index >= due;
  });
  session.state = fresh;
  session.applyConfig(await session.api(`/api/participants/${token}/config`));
  const refused = {
    status: code,
    message: message.slice(0, 500),
    value: item.body.value,
    set_aside: kept.slice(0, 50).map((queued) => queued.body.trial_index),
  };
  session.recordEvent("answer_refused", refused, item.body.trial_index);
  const which = t(due === item.body.trial_index ? "refused.this" : "refused.earlier");
  runTrialAt(session, due, t("refused.again", { which, message }));
}
