// A refused answer (recovery.js), on a session on the fake page: the page asks the first trial
// the server still needs again, on the session's own version, saying why; or it stops when the
// session went on elsewhere or is gone.

import assert from "node:assert/strict";
import { afterEach, beforeEach, mock, test } from "node:test";
import { t } from "../../web/static/messages.js";
import { runTrialAt } from "../../web/static/timeline.js";
import { fakeSession, idle, pageConfig, sent, sessionState } from "./fakes.mjs";

beforeEach(() => mock.timers.enable({ apis: ["setTimeout", "Date"] }));
afterEach(() => mock.timers.reset());

const TOO_HIGH = "Input should be less than or equal to 5";
const refuse = { status: 422, json: { detail: [{ msg: TOO_HIGH }] } };
const events = (server, kind) =>
  sent(server, "/events", "POST")
    .map((request) => request.body)
    .filter((body) => body.kind === kind);

// A session at trial 0 whose server refuses the answers listed in `refused` (by trial index) and
// then says the session is at `fresh`.
async function refusing(refused, fresh, config = {}) {
  const page = fakeSession({
    config,
    handler: ({ method, url, body }) => {
      if (url.endsWith("/responses")) return refused.includes(body.trial_index) ? refuse : {};
      if (url === "/api/participants/tok" && method === "GET") return fresh();
      if (url === "/api/participants/tok/config") {
        return { json: pageConfig({ version: 2, texts: { ...pageConfig().texts, title: "v2" } }) };
      }
    },
  });
  await page.session.useState(sessionState());
  runTrialAt(page.session, 0);
  await idle();
  return page;
}

test("a refused answer is asked again, saying why, on the session's own version", async () => {
  const { session, document, plugin, server, storage } = await refusing([0], () => ({
    json: sessionState({ version: 2, next_index: 0 }),
  }));
  plugin.runs[0].answer(9); // the page goes on to trial 1 until the server refuses it
  await idle();
  assert.equal(plugin.runs.length, 3);
  assert.equal(plugin.runs[1].aborted, true);
  const again = plugin.runs[2].params;
  assert.equal(again.index, 0);
  assert.equal(again.notice, t("refused.again", { which: t("refused.this"), message: TOO_HIGH }));
  assert.match(again.notice, /was not stored/);
  assert.equal(session.config.version, 2);
  assert.equal(document.title, "v2");
  const [event] = events(server, "answer_refused");
  assert.deepEqual(event.detail, { status: 422, message: TOO_HIGH, value: 9, set_aside: [0] });
  assert.equal(event.trial_index, 0);
  const kept = JSON.parse(storage.getItem("perceptlab.demo.outbox.tok.refused"));
  assert.deepEqual(
    kept.map((item) => [item.kind, item.body.trial_index, item.body.value]),
    [["response", 0, 9]],
  );
  assert.equal(document.body.dataset.screen, "trial");
  plugin.runs[2].answer(4); // the page goes on: the new answer is sent
  await idle();
  assert.deepEqual(
    sent(server, "/responses").map((request) => request.body.value),
    [9, 4],
  );
  assert.equal(plugin.runs[3].params.index, 1);
});

test("the answers given after a refused one are set aside with it, and it is asked again", async () => {
  let refuseNow;
  const held = new Promise((resolve) => (refuseNow = () => resolve(refuse)));
  const page = fakeSession({
    handler: ({ method, url }) => {
      if (url.endsWith("/responses")) return held;
      if (url.endsWith("/config")) return { json: pageConfig() };
      if (url === "/api/participants/tok" && method === "GET") return { json: sessionState() };
    },
  });
  const { session, plugin, server } = page;
  await session.useState(sessionState());
  runTrialAt(session, 0);
  await idle();
  plugin.runs[0].answer(9);
  await idle();
  plugin.runs[1].answer(2); // while the server has not answered the first
  await idle();
  refuseNow();
  await idle();
  const [event] = events(server, "answer_refused");
  assert.deepEqual(event.detail.set_aside, [0, 1]);
  const again = plugin.runs.at(-1).params;
  assert.equal(again.index, 0);
  assert.equal(again.notice, t("refused.again", { which: t("refused.this"), message: TOO_HIGH }));
  assert.equal(session.outbox.size, 0);
});

test("refused because the session went on elsewhere: the page stops and says so", async () => {
  const { document, plugin, storage } = await refusing([0], () => ({
    json: sessionState({ next_index: 3 }),
  }));
  plugin.runs[0].answer(9);
  await idle();
  assert.equal(document.body.dataset.screen, "stale");
  const where = t("stale.further");
  assert.equal(document.getElementById("stale-text").textContent, t("stale.went_on", { where }));
  assert.equal(plugin.runs.length, 2);
  assert.equal(plugin.runs[1].aborted, true);
  const kept = JSON.parse(storage.getItem("perceptlab.demo.outbox.tok.refused"));
  assert.equal(kept[0].body.value, 9);
});

test("refused, and the session is gone (deleted): the page stops", async () => {
  const { document, plugin } = await refusing([0], () => ({
    status: 404,
    json: { detail: "gone" },
  }));
  plugin.runs[0].answer(9);
  await idle();
  assert.equal(document.body.dataset.screen, "stale");
  assert.equal(document.getElementById("stale-text").textContent, t("stale.gone"));
});
