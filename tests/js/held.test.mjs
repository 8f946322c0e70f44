// The end of a session the design's quality rules hold back (timeline.js): the server's reply
// has no code, so the page shows none and goes nowhere; it says the session is kept for review.

import assert from "node:assert/strict";
import { afterEach, beforeEach, mock, test } from "node:test";
import { runTrialAt } from "../../web/static/timeline.js";
import { fakeSession, idle, sessionState } from "./fakes.mjs";

beforeEach(() => mock.timers.enable({ apis: ["setTimeout", "Date"] }));
afterEach(() => mock.timers.reset());

test("a held session ends with no code, no panel redirect, and the review line", async () => {
  const done = { completion_code: null, held: true, redirect_url: null, submit_url: null };
  const { session, document, window, plugin } = fakeSession({
    handler: ({ url }) => (url.endsWith("/complete") ? { json: done } : undefined),
  });
  await session.useState(sessionState({ trials: 1, next_index: 0 }));
  runTrialAt(session, 0);
  await idle();
  plugin.runs[0].answer(4);
  await idle();
  const shown = (id) => !document.getElementById(id).hidden;
  assert.equal(document.body.dataset.screen, "done");
  assert.equal(document.getElementById("completion-code").textContent, "");
  assert.deepEqual(["code-line", "code-link", "code-panel", "held"].map(shown), [
    false,
    false,
    false,
    true,
  ]);
  assert.deepEqual(window.location.assigned, []);
});
