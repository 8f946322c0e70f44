// A study a newcomer cannot start now (the config's `entry`: paused, closed, a panel's link
// without its id) says so on the first screen, in the catalog's words, before any consent; a
// browser that has a session resumes it all the same (a session started may always finish).

import assert from "node:assert/strict";
import { test } from "node:test";
import { t } from "../../web/static/messages.js";
import { start } from "../../web/static/start.js";
import { fakeSession, idle, sent, sessionState } from "./fakes.mjs";

const NO_ID = { problem: "no_panel_id", panel: "MTurk", param: "workerId" };

test("a paused, closed or wrongly entered study says so instead of the consent", async () => {
  for (const entry of [{ problem: "paused" }, { problem: "closed" }, NO_ID]) {
    const { session, document, server } = fakeSession({ config: { entry } });
    document.getElementById("consent-text").textContent = "Consent";
    await start(session);
    assert.equal(document.body.dataset.screen, "closed");
    assert.equal(document.getElementById("screen-consent").hidden, true);
    const text = document.getElementById("closed-text").textContent;
    assert.equal(text, t(`entry.${entry.problem}`, entry));
    assert.equal(sent(server, "/participants", "POST").length, 0, "nothing is started");
  }
  const said = t("entry.no_panel_id", NO_ID);
  assert.ok(said.includes("MTurk") && said.includes("workerId"), said);
});

test("a session this browser has resumes on a paused study", async () => {
  const { session, document, plugin, storage } = fakeSession({
    config: { entry: { problem: "paused" } },
    handler: ({ url }) =>
      url === "/api/participants/tok" ? { json: sessionState({ next_index: 1 }) } : undefined,
  });
  storage.setItem("perceptlab.client", "browser-id");
  storage.setItem("perceptlab.demo.token.browser-id", "tok");
  await start(session);
  await idle();
  assert.equal(document.body.dataset.screen, "trial");
  assert.equal(plugin.runs[0].params.index, 1);
});
