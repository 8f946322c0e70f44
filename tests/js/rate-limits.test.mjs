// A server that says "too many requests" (429 with Retry-After, as the per-token limits do) is
// waited out by every part of the page: the heartbeat sends no beat before then, the outbox keeps
// an event and the answers after it until then (and loses none), the API client retries then.

import assert from "node:assert/strict";
import { afterEach, beforeEach, mock, test } from "node:test";
import { createApi } from "../../web/static/net/api.js";
import { INTERVAL_MS, startHeartbeat } from "../../web/static/net/heartbeat.js";
import { Outbox } from "../../web/static/net/outbox.js";
import { memoryStorage } from "../../web/static/participant/storage.js";
import { elapse, fakeServer, idle } from "./fakes.mjs";

beforeEach(() => mock.timers.enable({ apis: ["setTimeout", "setInterval", "Date"] }));
afterEach(() => mock.timers.reset());

const tooMany = (seconds) => ({
  status: 429,
  json: { detail: [{ loc: ["token"], msg: "too many requests", type: "rate_limited" }] },
  headers: { "Retry-After": String(seconds) },
});

function fakeDocument() {
  const listeners = [];
  return {
    hidden: false,
    addEventListener: (type, listener) => listeners.push([type, listener]),
    show() {
      for (const [type, listener] of listeners) if (type === "visibilitychange") listener();
    },
  };
}

test("the heartbeat sends no beat until a 429's Retry-After has passed", async () => {
  const server = fakeServer(() => (server.requests.length === 1 ? tooMany(50) : { status: 204 }));
  const document = fakeDocument();
  startHeartbeat("tok", () => false, { document, fetch: server.fetch });
  await idle();
  assert.equal(server.requests.length, 1);
  await elapse(mock, 2 * INTERVAL_MS, 1000); // two beats due, both within the 50 s
  document.show(); // shown again: also within them
  await idle();
  assert.equal(server.requests.length, 1);
  await elapse(mock, INTERVAL_MS, 1000); // 60 s: past them
  assert.equal(server.requests.length, 2);
  await elapse(mock, INTERVAL_MS, 1000);
  assert.equal(server.requests.length, 3, "beats go on every 20 s once the server takes them");
  assert.equal(server.requests[0].url, "/api/participants/tok/heartbeat");
});

test("a session just started beats first after the interval, then every 20 s", async () => {
  const server = fakeServer(() => ({ status: 204 }));
  startHeartbeat(
    "tok",
    () => false,
    { document: fakeDocument(), fetch: server.fetch },
    { now: false },
  );
  await idle();
  assert.equal(server.requests.length, 0, "the start told the server already");
  await elapse(mock, INTERVAL_MS, 1000);
  assert.equal(server.requests.length, 1);
  await elapse(mock, INTERVAL_MS, 1000);
  assert.equal(server.requests.length, 2);
});

test("the outbox keeps a refused event until Retry-After, then sends it and the answer after it", async () => {
  const server = fakeServer((request) =>
    request.url.endsWith("/events") && server.requests.length === 1 ? tooMany(2) : { status: 200 },
  );
  const storage = memoryStorage();
  const outbox = new Outbox("perceptlab.demo.outbox.tok", { storage, fetch: server.fetch });
  outbox.push("event", "/api/participants/tok/events", { kind: "focus_lost" });
  outbox.push("response", "/api/participants/tok/responses", { trial_index: 0, value: 3 });
  await idle();
  assert.equal(server.requests.length, 1);
  outbox.flush(); // a new answer or the network coming back does not cut the wait short
  await elapse(mock, 1900);
  assert.equal(server.requests.length, 1);
  assert.equal(outbox.size, 2, "both wait in storage meanwhile");
  await elapse(mock, 100);
  await idle();
  assert.deepEqual(
    server.requests.map((r) => r.url),
    [
      "/api/participants/tok/events",
      "/api/participants/tok/events",
      "/api/participants/tok/responses",
    ],
  );
  assert.equal(outbox.size, 0);
});

test("the API client waits a 429's Retry-After, then retries", async () => {
  const server = fakeServer(() =>
    server.requests.length === 1 ? tooMany(3) : { status: 200, json: { ok: true } },
  );
  const said = [];
  const api = createApi({ fetch: server.fetch, onRetrying: (s) => said.push(s) });
  const reply = api("/api/participants/tok");
  await elapse(mock, 2900);
  assert.equal(server.requests.length, 1);
  await elapse(mock, 100);
  assert.deepEqual(await reply, { ok: true });
  assert.deepEqual(said, [3]);
});
