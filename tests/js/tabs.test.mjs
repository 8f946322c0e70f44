// One page runs a session (tabs.js): a tab that another tab took the session from stops, and so
// does a page whose session went on elsewhere (the server's state is past this page).

import assert from "node:assert/strict";
import { afterEach, beforeEach, mock, test } from "node:test";
import { t } from "../../web/static/messages.js";
import { checkFresh, wentOnElsewhere } from "../../web/static/participant/tabs.js";
import { runTrialAt } from "../../web/static/timeline.js";
import { fakeSession, HANG, idle, sent, sessionState } from "./fakes.mjs";

beforeEach(() => mock.timers.enable({ apis: ["setTimeout", "Date"] }));
afterEach(() => mock.timers.reset());

const TAB_KEY = "perceptlab.demo.tab.tok";
const staleText = (document) => document.getElementById("stale-text").textContent;

// A session on its trial `at`, the server then saying `fresh` (its GET of the session).
// While `held`, the server does not answer events.
async function onTrial(at, fresh = () => sessionState({ next_index: at }), held = false) {
  const page = fakeSession({
    handler: ({ method, url }) => {
      if (method === "GET" && url === "/api/participants/tok") return { json: fresh() };
      if (url.endsWith("/events") && held) return HANG;
    },
  });
  await page.session.useState(sessionState({ next_index: at }));
  runTrialAt(page.session, at);
  await idle();
  return page;
}

test("the tab claims its session in storage", async () => {
  const { session, storage } = await onTrial(0);
  assert.equal(storage.getItem(TAB_KEY), session.tab);
  assert.match(session.tab, /^[0-9a-f]{32}$/);
});

test("another tab claiming the session stops this one, which then sends nothing", async () => {
  const { session, document, window, plugin, server } = await onTrial(1);
  window.dispatch("storage", { key: TAB_KEY, newValue: "another-tab" });
  assert.equal(document.body.dataset.screen, "stale");
  assert.equal(staleText(document), t("stale.other_tab"));
  assert.equal(document.getElementById("status").hidden, true);
  assert.equal(document.getElementById("withdraw-bar").hidden, true);
  assert.equal(plugin.runs[0].aborted, true);
  assert.equal(session.outbox.stopped, true);
  const before = server.requests.length;
  session.recordEvent("focus_lost");
  await idle();
  assert.equal(server.requests.length, before);
});

test("storage events that are not another tab's claim are ignored", async () => {
  const { session, document, window } = await onTrial(1);
  window.dispatch("storage", { key: "perceptlab.demo.outbox.tok", newValue: "[]" });
  window.dispatch("storage", { key: TAB_KEY, newValue: null }); // storage cleared
  window.dispatch("storage", { key: TAB_KEY, newValue: session.tab });
  assert.equal(document.body.dataset.screen, "trial");
});

test("a session completed in this tab is not stopped by another tab opening it", async () => {
  const { document, window } = await onTrial(1);
  document.body.dataset.screen = "done";
  window.dispatch("storage", { key: TAB_KEY, newValue: "another-tab" });
  assert.equal(document.body.dataset.screen, "done");
});

test("went on elsewhere: another browser answered further, so this page stops", async () => {
  const further = () => sessionState({ next_index: 3 });
  const { session, document, storage, server } = await onTrial(1, further, true);
  session.recordEvent("visibility_visible"); // waiting in the outbox: it is about trial 1
  await checkFresh(session);
  await idle();
  assert.equal(document.body.dataset.screen, "stale");
  const where = t("stale.further");
  assert.equal(staleText(document), t("stale.went_on", { where }));
  assert.equal(sent(server, "/api/participants/tok", "GET").length, 1);
  assert.equal(session.outbox.size, 0);
  const setAside = JSON.parse(storage.getItem("perceptlab.demo.outbox.tok.refused"));
  assert.deepEqual(
    setAside.map((item) => item.body.kind),
    ["visibility_visible"],
  );
});

test("went on elsewhere: the session was completed there", async () => {
  const { session, document } = await onTrial(2, () =>
    sessionState({ next_index: null, completed: true }),
  );
  await checkFresh(session);
  assert.equal(staleText(document), t("stale.completed_elsewhere"));
});

test("the server at this page's own position, or behind it, is not 'elsewhere'", async () => {
  const { session, document } = await onTrial(2);
  await checkFresh(session);
  assert.equal(document.body.dataset.screen, "trial");
  const trials = sessionState().trials;
  assert.equal(wentOnElsewhere({ next_index: 2, completed: false }, 2, trials), false);
  assert.equal(wentOnElsewhere({ next_index: 1, completed: false }, 2, trials), false);
  // This page sent its own last answer: the server has every answer because of it.
  assert.equal(wentOnElsewhere({ next_index: null, completed: false }, 4, trials), false);
  assert.equal(wentOnElsewhere({ next_index: null, completed: false }, 3, trials), true);
  assert.equal(wentOnElsewhere({ next_index: 3, completed: false }, 2, trials), true);
  assert.equal(wentOnElsewhere({ next_index: 2, completed: true }, 2, trials), true);
});

test("nothing is asked while the page is hidden, at its end, or waiting for its answers", async () => {
  const { session, document, server } = await onTrial(1, () => sessionState({ next_index: 3 }));
  const reads = () => sent(server, "/api/participants/tok", "GET").length;
  document.hidden = true;
  await checkFresh(session);
  document.hidden = false;
  session.settling = true;
  await checkFresh(session);
  session.settling = false;
  document.body.dataset.screen = "end";
  await checkFresh(session);
  assert.equal(reads(), 0);
  assert.equal(document.body.dataset.screen, "end");
});

test("an unreachable server or a refusal leaves the page as it is", async () => {
  const page = fakeSession({ handler: () => ({ status: 500 }) });
  await page.session.useState(sessionState({ next_index: 1 }));
  page.document.body.dataset.screen = "trial";
  await checkFresh(page.session);
  assert.equal(page.document.body.dataset.screen, "trial");
});
