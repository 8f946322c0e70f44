// "Stop and withdraw" (withdrawal.js): asked first, the trial stops meanwhile and starts again if
// the participant goes on; withdrawing deletes the answers (nothing more is sent) or keeps them
// (what waits is sent first), as the design says.

import assert from "node:assert/strict";
import { afterEach, beforeEach, mock, test } from "node:test";
import { t } from "../../web/static/messages.js";
import { runTrialAt } from "../../web/static/timeline.js";
import {
  askWithdraw,
  cancelWithdraw,
  confirmWithdraw,
  onWithdrawKey,
} from "../../web/static/participant/withdrawal.js";
import { fakeSession, HANG, idle, sent, sessionState } from "./fakes.mjs";

beforeEach(() => mock.timers.enable({ apis: ["setTimeout", "Date"] }));
afterEach(() => mock.timers.reset());

const OUTBOX = "perceptlab.demo.outbox.tok";

// A session on trial 1 with its answer to trial 0 still unsent (the server holds it until
// `release()`), the withdrawal confirmed by a server answering `withdrawn`.
async function withdrawing({ config = {}, withdrawn = { json: { deleted: true } } } = {}) {
  let release;
  const held = new Promise((resolve) => (release = () => resolve({ status: 201 })));
  const page = fakeSession({
    config,
    handler: ({ url }) => {
      if (url.endsWith("/responses")) return held;
      if (url.endsWith("/events")) return HANG;
      if (url.endsWith("/withdraw")) return withdrawn;
    },
  });
  const { session, plugin, storage } = page;
  storage.setItem("perceptlab.client", "browser-id"); // this browser's id (identity.js)
  await session.useState(sessionState());
  runTrialAt(session, 0);
  await idle();
  plugin.runs[0].answer(3);
  await idle();
  return { ...page, release };
}

test("asked first: the trial stops, and going on starts it again from its beginning", async () => {
  const { session, document, plugin } = await withdrawing();
  askWithdraw(session);
  assert.equal(document.body.dataset.screen, "withdraw");
  assert.equal(document.activeElement.id, "withdraw-cancel");
  assert.equal(plugin.runs[1].aborted, true);
  cancelWithdraw(session);
  await idle();
  assert.equal(document.body.dataset.screen, "trial");
  assert.equal(plugin.runs[2].params.index, 1);
});

test("withdrawn with deletion: nothing more is sent, and the outbox is emptied", async () => {
  const { session, document, server, storage } = await withdrawing();
  assert.equal(session.store.get("token.browser-id"), "tok");
  askWithdraw(session);
  await confirmWithdraw(session);
  assert.equal(session.outbox.stopped, true);
  assert.equal(storage.getItem(OUTBOX), null);
  assert.equal(storage.getItem(`${OUTBOX}.refused`), null);
  assert.equal(sent(server, "/withdraw", "POST").length, 1);
  assert.equal(document.body.dataset.screen, "withdrawn");
  assert.equal(document.getElementById("withdrawn-text").textContent, t("withdrawn.deleted"));
  assert.equal(session.store.get("token.browser-id"), null);
  assert.equal(session.stopped, true);
  assert.equal(document.querySelector("#screen-withdrawn .panel-return").hidden, true);
});

test("withdrawn keeping the answers: what waits is sent first", async () => {
  const kept = { json: { deleted: false } };
  const config = { withdrawal: "keep", recruitment: "prolific" };
  const { session, document, server, release } = await withdrawing({ config, withdrawn: kept });
  askWithdraw(session);
  const confirmed = confirmWithdraw(session);
  await idle();
  assert.equal(sent(server, "/withdraw").length, 0, "not before the answers are stored");
  assert.equal(document.getElementById("withdraw-confirm").disabled, true);
  onWithdrawKey(session, { key: "Escape", preventDefault() {} }); // too late to go on
  assert.equal(document.body.dataset.screen, "withdraw");
  release();
  await confirmed;
  const order = server.requests.map((r) => r.url.split("/").at(-1)).filter((x) => x !== "events");
  assert.deepEqual(order.slice(-2), ["responses", "withdraw"]);
  assert.equal(document.getElementById("withdrawn-text").textContent, t("withdrawn.kept"));
  const line = document.querySelector("#screen-withdrawn .panel-return");
  assert.equal(line.hidden, false);
  assert.equal(line.textContent, t("return.prolific"));
});

test("a withdrawal the server refuses says so, and can be tried again", async () => {
  const refused = { status: 409, json: { detail: "The session is complete." } };
  const { session, document } = await withdrawing({ withdrawn: refused });
  askWithdraw(session);
  await confirmWithdraw(session);
  assert.equal(document.body.dataset.screen, "error");
  const message = "The session is complete.";
  assert.equal(
    document.getElementById("error-text").textContent,
    t("withdrawn.failed", { message }),
  );
  assert.equal(document.getElementById("withdraw-confirm").disabled, false);
});
