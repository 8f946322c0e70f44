// One page runs a session. A tab that opens it (in this browser) stops the tab that had it, which
// would otherwise answer trials twice and overwrite the outbox they share; and a page whose
// session went on without it (another browser answered, or completed it) stops too.

import { request } from "../net/api.js";
import { t } from "../messages.js";

// This tab claims the session `token`; when another tab claims it, this one stops.
export function claimTab(session, token) {
  const key = session.store.key(`tab.${token}`);
  session.storage.setItem(key, session.tab);
  session.window.addEventListener("storage", (event) => {
    if (event.key !== key || !event.newValue || event.newValue === session.tab) return;
    if (session.stopped || session.screen === "done") return;
    session.screens.stop(t("stale.other_tab"));
  });
}

// Whether the session as the server has it (`fresh`) went on past this page, which has answered
// up to `position`. The server is also ahead when this page has sent its own last answer.
export function wentOnElsewhere(fresh, position, trials) {
  const ownLast = fresh.next_index === null && position >= trials.length;
  return fresh.completed || (!ownLast && (fresh.next_index ?? Infinity) > position);
}

// Read the session again (when the page is shown or focused again) and stop if it went on
// elsewhere.
export async function checkFresh(session) {
  if (!session.state || session.stopped || session.document.hidden) return;
  const screen = session.screen;
  if (screen === "done" || screen === "end" || session.settling) return;
  let fresh;
  try {
    const reply = await request(session.fetch, `/api/participants/${session.state.token}`);
    // Unreachable: the outbox will say so. Refused: that shows when this page next sends.
    if (!reply?.ok) return;
    fresh = await reply.json();
  } catch {
    return;
  }
  // While the request was out, this page may have sent its last answer and be finishing, or
  // be waiting for an adaptive session's next trial: then the server is ahead because of it.
  const now = session.screen;
  if (session.stopped || session.settling || now === "done" || now === "end") return;
  if (wentOnElsewhere(fresh, session.position, session.state.trials)) wentOn(session, fresh);
}

// The session went on elsewhere: what waits in this page's outbox answers trials that are answered
// there, so it is kept aside (a reload then resumes from the server's state), and the page stops.
export function wentOn(session, fresh) {
  session.outbox.setAside(() => true);
  if (fresh.completed) {
    return session.screens.stop(t("stale.completed_elsewhere"));
  }
  const where = t(fresh.next_index === null ? "stale.all_answered" : "stale.further");
  session.screens.stop(t("stale.went_on", { where }));
}
