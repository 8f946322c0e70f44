// The outbox (outbox.js): answers wait in storage until the server has them, sent in order on the
// shared retry policy; a busy server's Retry-After is kept; a refused answer stops the queue.

import assert from "node:assert/strict";
import { afterEach, beforeEach, mock, test } from "node:test";
import { Outbox } from "../../web/static/net/outbox.js";
import { REQUEST_TIMEOUT_MS } from "../../web/static/net/retry.js";
import { memoryStorage } from "../../web/static/participant/storage.js";
import { elapse, fakeServer, HANG, idle, OFFLINE } from "./fakes.mjs";

beforeEach(() => mock.timers.enable({ apis: ["setTimeout", "Date"] }));
afterEach(() => mock.timers.reset());

const KEY = "perceptlab.demo.outbox.tok";
const answer = (index) => ({ trial_index: index, value: 3, idempotency_key: `key-${index}` });

function outboxOn(handler, storage = memoryStorage()) {
  const server = fakeServer(handler);
  const changes = [];
  const refusals = [];
  const outbox = new Outbox(KEY, {
    storage,
    fetch: server.fetch,
    onChange: (change) => changes.push(change),
    onRefused: (refused) => refusals.push(refused),
  });
  return { outbox, server, storage, changes, refusals };
}

test("answers are sent in order, kept in storage until stored", async () => {
  const { outbox, server, storage } = outboxOn(() => ({ status: 201, json: {} }));
  outbox.push("response", "/api/participants/tok/responses", answer(0));
  outbox.push("event", "/api/participants/tok/events", { kind: "focus_lost" });
  assert.equal(JSON.parse(storage.getItem(KEY)).length, 2);
  await outbox.flush();
  assert.deepEqual(
    server.requests.map((r) => [r.method, r.url, r.body]),
    [
      ["POST", "/api/participants/tok/responses", answer(0)],
      ["POST", "/api/participants/tok/events", { kind: "focus_lost" }],
    ],
  );
  assert.deepEqual(server.requests[0].headers, { "Content-Type": "application/json" });
  assert.deepEqual(JSON.parse(storage.getItem(KEY)), []);
});

test("a reloaded page's outbox sends what the last one left", async () => {
  const storage = memoryStorage();
  storage.setItem(KEY, JSON.stringify([{ kind: "response", url: "/r", body: answer(2) }]));
  const { outbox, server } = outboxOn(() => ({ status: 201 }), storage);
  assert.equal(outbox.lastResponseIndex(), 2);
  await outbox.flush();
  assert.deepEqual(server.requests[0].body, answer(2));
});

test("offline: retried on the shared backoff, and a flush (back online) retries at once", async () => {
  let online = false;
  const { outbox, server, changes } = outboxOn(() => (online ? { status: 201 } : OFFLINE));
  outbox.push("response", "/r", answer(0));
  await elapse(mock, 250 + 500 + 1000, 10);
  assert.equal(server.requests.length, 4);
  assert.deepEqual(
    changes.filter((change) => change.waiting).map(({ failures, waiting }) => [failures, waiting]),
    [
      [1, 250],
      [2, 500],
      [3, 1000],
      [4, 2000],
    ],
  );
  online = true;
  outbox.flush(); // long before the 2 s are up
  await idle();
  assert.equal(server.requests.length, 5);
  assert.equal(outbox.size, 0);
});

test("a hung send is aborted after 15 s and sent again", async () => {
  const { outbox, server } = outboxOn(() =>
    server.requests.length === 1 ? HANG : { status: 201 },
  );
  outbox.push("response", "/r", answer(0));
  await elapse(mock, REQUEST_TIMEOUT_MS + 250, 250);
  assert.equal(server.requests.length, 2);
  assert.equal(outbox.size, 0);
});

test("a busy server's Retry-After is waited out, even when flushed meanwhile", async () => {
  const busy = { status: 503, headers: { "Retry-After": "3" } };
  const { outbox, server, changes } = outboxOn(() => (server.requests.length === 1 ? busy : {}));
  outbox.push("response", "/r", answer(0));
  await idle();
  assert.equal(changes.at(-1).waiting, 3000);
  outbox.flush();
  await elapse(mock, 2900);
  assert.equal(server.requests.length, 1);
  await elapse(mock, 100);
  assert.equal(server.requests.length, 2);
  assert.equal(outbox.size, 0);
});

test("a refused answer stops the queue and is handed over; set aside, the queue goes on", async () => {
  const refusal = { status: 422, json: { detail: [{ msg: "Input should be at most 5" }] } };
  const { outbox, server, storage, refusals } = outboxOn((request) =>
    request.body.trial_index === 1 ? refusal : { status: 201 },
  );
  outbox.push("response", "/r", answer(1));
  outbox.push("response", "/r", answer(2));
  outbox.push("event", "/e", { kind: "focus_lost", trial_index: null });
  await outbox.flush();
  assert.equal(server.requests.length, 1);
  assert.deepEqual(refusals, [
    {
      item: { kind: "response", url: "/r", body: answer(1) },
      status: 422,
      message: "Input should be at most 5",
    },
  ]);
  await outbox.flush();
  assert.equal(server.requests.length, 1, "the queue waits while the refusal is dealt with");
  const taken = outbox.setAside((item) => item.kind === "response");
  assert.deepEqual(
    taken.map((item) => item.body.trial_index),
    [1, 2],
  );
  assert.deepEqual(JSON.parse(storage.getItem(`${KEY}.refused`)), taken);
  await outbox.flush();
  assert.deepEqual(server.requests.at(-1).body, { kind: "focus_lost", trial_index: null });
  assert.equal(outbox.size, 0);
});

test("a refused event is dropped: events never stop the queue", async (t) => {
  t.mock.method(console, "warn", () => {});
  const { outbox, server, refusals } = outboxOn((request) =>
    request.url === "/e" ? { status: 400, json: { detail: "bad" } } : { status: 201 },
  );
  outbox.push("event", "/e", { kind: "x" });
  outbox.push("response", "/r", answer(0));
  await outbox.flush();
  assert.equal(server.requests.length, 2);
  assert.deepEqual(refusals, []);
  assert.equal(outbox.size, 0);
});

test("stopped, it sends and stores nothing more", async () => {
  const { outbox, server, storage } = outboxOn(() => HANG);
  outbox.push("response", "/r", answer(0));
  outbox.stop();
  outbox.push("response", "/r", answer(1));
  await elapse(mock, REQUEST_TIMEOUT_MS + 1000, 500);
  assert.equal(server.requests.length, 1);
  assert.equal(JSON.parse(storage.getItem(KEY)).length, 1);
});

// A trial's `played` event held for its answer (one request per trial, timeline.js).
const played = (index) => ({ kind: "played", detail: { plays: 1 }, trial_index: index });
const HOLD = { holdMs: 5000 };

test("a held event rides on its trial's answer: one request, stored once", async () => {
  const { outbox, server, storage } = outboxOn(() => ({ status: 200, json: {} }));
  outbox.push("event", "/api/participants/tok/events", played(0), HOLD);
  await elapse(mock, 1000);
  assert.equal(server.requests.length, 0, "held: nothing sent yet");
  assert.equal(outbox.size, 1, "the held event counts as waiting");
  assert.equal(JSON.parse(storage.getItem(KEY)).length, 1, "and waits in storage");
  outbox.push("response", "/api/participants/tok/responses", answer(0));
  await outbox.flush();
  assert.deepEqual(
    server.requests.map((r) => [r.url, r.body]),
    [["/api/participants/tok/responses", { ...answer(0), events: [played(0)] }]],
  );
  assert.equal(outbox.size, 0);
});

test("a held event with no answer within its hold is sent alone", async () => {
  const { outbox, server } = outboxOn(() => ({ status: 204 }));
  outbox.push("event", "/api/participants/tok/events", played(0), HOLD);
  await elapse(mock, 4900);
  assert.equal(server.requests.length, 0);
  await elapse(mock, 200);
  assert.deepEqual(
    server.requests.map((r) => r.body),
    [played(0)],
  );
  outbox.push("response", "/api/participants/tok/responses", answer(0));
  await outbox.flush();
  assert.deepEqual(server.requests[1].body, answer(0), "sent already: not carried again");
});

test("another trial's answer releases a held event, sent first; release() sends at once", async () => {
  const { outbox, server } = outboxOn(() => ({ status: 200, json: {} }));
  outbox.push("event", "/api/participants/tok/events", played(3), HOLD);
  outbox.push("response", "/api/participants/tok/responses", answer(4));
  await outbox.flush();
  assert.deepEqual(
    server.requests.map((r) => r.body),
    [played(3), answer(4)],
  );
  outbox.push("event", "/api/participants/tok/events", played(5), HOLD);
  await outbox.release(); // resolves once sent, not 5 s later
  assert.deepEqual(server.requests[2].body, played(5));
});

test("a reloaded page sends the held events the last one left at once", async () => {
  const first = outboxOn(() => ({ status: 200 }));
  first.outbox.push("event", "/api/participants/tok/events", played(1), HOLD);
  first.outbox.stop(); // the page is gone; its storage stays
  const { outbox, server } = outboxOn(() => ({ status: 204 }), first.storage);
  await outbox.flush();
  assert.deepEqual(
    server.requests.map((r) => r.body),
    [played(1)],
  );
});

test("more held events than an answer may carry go alone, before it", async () => {
  const { outbox, server } = outboxOn(() => ({ status: 200, json: {} }));
  for (let plays = 1; plays <= 9; plays += 1) {
    outbox.push("event", "/api/participants/tok/events", { ...played(0), detail: { plays } }, HOLD);
  }
  outbox.push("response", "/api/participants/tok/responses", answer(0));
  await outbox.flush();
  assert.equal(server.requests.length, 10, "nine events, then the answer");
  assert.deepEqual(server.requests.at(-1).body, answer(0), "carrying none");
  assert.deepEqual(
    server.requests.slice(0, 9).map((r) => r.body.detail.plays),
    [1, 2, 3, 4, 5, 6, 7, 8, 9],
  );
});

test("a refused answer's carried events are sent alone before the refusal is handed over", async () => {
  const refusal = {
    status: 422,
    json: { detail: [{ loc: ["value"], msg: "value must be 1 to 5" }] },
  };
  const { outbox, server, refusals } = outboxOn((request) =>
    request.url.endsWith("/responses") ? refusal : { status: 204 },
  );
  outbox.push("event", "/api/participants/tok/events", played(1), HOLD);
  outbox.push("response", "/api/participants/tok/responses", answer(1));
  await outbox.flush();
  assert.deepEqual(
    server.requests.map((r) => [r.url, r.body]),
    [
      ["/api/participants/tok/responses", { ...answer(1), events: [played(1)] }],
      ["/api/participants/tok/events", played(1)],
      ["/api/participants/tok/responses", answer(1)],
    ],
  );
  assert.equal(refusals.length, 1, "handed over once the server knows the play");
  assert.deepEqual(refusals[0].item.body, answer(1));
  assert.equal(outbox.size, 1, "the refused answer waits, as before");
});
