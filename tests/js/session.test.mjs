// The session's way in and through (start.js, timeline.js, panel.js) on the fake page: a resumed
// session through a busy server, the trial type taken from the page config, the end, and the
// panel's way back.

import assert from "node:assert/strict";
import { afterEach, beforeEach, mock, test } from "node:test";
import { noConsentUrl } from "../../web/static/participant/panel.js";
import { decline, start } from "../../web/static/start.js";
import { PLUGINS, runTrialAt } from "../../web/static/timeline.js";
import { t } from "../../web/static/messages.js";
import { elapse, fakePlugin, fakeSession, idle, pageConfig, sent, sessionState } from "./fakes.mjs";

beforeEach(() => mock.timers.enable({ apis: ["setTimeout", "Date"] }));
afterEach(() => mock.timers.reset());

const status = (document) => document.getElementById("status");

test("a resumed session waits out a busy server's 503, saying so, then goes on", async () => {
  let busy = true;
  const { session, document, plugin, storage, server } = fakeSession({
    handler: ({ method, url }) => {
      if (method !== "GET" || url !== "/api/participants/tok") return undefined;
      if (busy) return { status: 503, json: { detail: "busy" }, headers: { "Retry-After": "2" } };
      return { json: sessionState({ next_index: 2 }) };
    },
  });
  storage.setItem("perceptlab.client", "browser-id");
  storage.setItem("perceptlab.demo.token.browser-id", "tok");
  start(session);
  await idle();
  assert.equal(status(document).hidden, false);
  assert.equal(status(document).textContent, t("status.retrying", { seconds: 2 }));
  busy = false;
  await elapse(mock, 2000);
  assert.equal(status(document).hidden, true);
  assert.equal(document.body.dataset.screen, "trial");
  assert.equal(plugin.runs[0].params.index, 2);
  const [resumed] = sent(server, "/events").filter((request) => request.body.kind === "resumed");
  assert.deepEqual(resumed.body.detail, { at_trial: 2 });
});

test("a stored token the server no longer knows starts over at the consent", async () => {
  const { session, document, storage } = fakeSession({
    handler: ({ url }) => (url === "/api/participants/old" ? { status: 404 } : undefined),
  });
  storage.setItem("perceptlab.client", "browser-id");
  storage.setItem("perceptlab.demo.token.browser-id", "old");
  document.getElementById("consent-text").textContent = "Consent";
  await start(session);
  assert.equal(document.body.dataset.screen, "consent");
  assert.equal(storage.getItem("perceptlab.demo.token.browser-id"), null);
});

test("the timeline runs the trial type the page config names, with its parameters", async () => {
  const rating = fakePlugin();
  const choice = fakePlugin();
  choice.parameters = (trial, config) => ({ clip_urls: [trial.clip_url], choice: config.choice });
  const config = { trial: "choice", choice: { presentation: "side_by_side", question: "Which?" } };
  const { session, document } = fakeSession({ config });
  session.plugins = { rating, choice };
  await session.useState(sessionState({ trials: 3 }));
  runTrialAt(session, 1);
  await idle();
  assert.equal(rating.runs.length, 0);
  const { params } = choice.runs[0];
  assert.equal(params.index, 1);
  assert.equal(params.progress, t("progress.trial", { n: 2, of: 3 }));
  assert.deepEqual(params.clip_urls, ["/clips/1.mp4"]);
  assert.equal(params.choice.presentation, "side_by_side");
  assert.equal(document.getElementById("stage").dataset.presentation, "side_by_side");
  assert.equal(document.getElementById("rating").hidden, true);
  assert.deepEqual(Object.keys(PLUGINS), ["rating", "choice"]);
  for (const type of Object.values(PLUGINS)) {
    assert.equal(typeof type.run, "function");
    assert.ok(type.info.name && type.info.parameters.index && type.info.data.value);
  }
});

test("the last answer stored, the session is completed and the page goes to the panel", async () => {
  const done = { completion_code: "C0DE", redirect_url: "https://panel.example/done?cc=C0DE" };
  const { session, document, window, plugin, server } = fakeSession({
    handler: ({ url }) => (url.endsWith("/complete") ? { json: done } : undefined),
  });
  await session.useState(sessionState({ trials: 2, next_index: 1 }));
  runTrialAt(session, 1);
  await idle();
  plugin.runs[0].answer(5);
  await idle();
  const urls = server.requests.map((request) => request.url.split("/").at(-1));
  assert.ok(urls.indexOf("responses") < urls.indexOf("complete"));
  assert.equal(document.body.dataset.screen, "done");
  assert.equal(document.getElementById("completion-code").textContent, "C0DE");
  assert.equal(document.getElementById("code-panel").hidden, false);
  assert.deepEqual(window.location.assigned, [done.redirect_url]);
});

test("answers the server lacks at the end are asked again from the first it needs", async () => {
  const missing = { status: 409, json: { detail: "Trial 0 has no answer." } };
  const { session, plugin } = fakeSession({
    handler: ({ method, url }) => {
      if (url.endsWith("/complete")) return missing;
      if (method === "GET" && url === "/api/participants/tok") {
        return { json: sessionState({ trials: 2, next_index: 0 }) };
      }
    },
  });
  await session.useState(sessionState({ trials: 2, next_index: 1 }));
  runTrialAt(session, 1);
  await idle();
  plugin.runs[0].answer(5);
  await idle();
  const again = plugin.runs.at(-1).params;
  assert.equal(again.index, 0);
  assert.equal(again.notice, t("refused.missing", { message: "Trial 0 has no answer." }));
});

test("declining on Prolific goes back with the no-consent code from the page config", () => {
  const url = "https://app.prolific.com/submissions/complete?cc=NOCONSENT";
  const config = { recruitment: "prolific", no_consent_code: "NOCONSENT", no_consent_url: url };
  const { session, document, window, server } = fakeSession({ config });
  decline(session);
  assert.equal(document.body.dataset.screen, "declined");
  const line = document.querySelector("#screen-declined .panel-return");
  assert.equal(line.textContent, t("return.prolific_code"));
  assert.deepEqual(window.location.assigned, [url]);
  assert.equal(server.requests.length, 0);
});

test("the no-consent URL: the config's, else none", () => {
  const url = "https://app.prolific.com/submissions/complete?cc=N";
  assert.equal(noConsentUrl(pageConfig({ recruitment: "prolific", no_consent_url: url })), url);
  assert.equal(noConsentUrl(pageConfig({ recruitment: "prolific", no_consent_url: null })), null);
  assert.equal(noConsentUrl(pageConfig({ recruitment: "mturk", no_consent_code: "N" })), null);
});

test("a device the design leaves out is told so and counted, and nothing starts", async () => {
  const { session, document, server } = fakeSession({ config: { devices: ["touch"] } });
  await start(session);
  assert.equal(document.body.dataset.screen, "device");
  const wanted = t("device.touch");
  assert.equal(document.getElementById("device-text").textContent, t("device.body", { wanted }));
  assert.deepEqual(
    server.requests.map((request) => [request.method, request.url, request.body]),
    [["POST", "/api/e/demo/device-refusals", { device_class: "desktop" }]],
  );
});
