// The API client (api.js): a request that hangs is aborted after 15 s and tried again; what may
// succeed later is retried on the shared policy (saying so); a refusal throws the server's reason.

import assert from "node:assert/strict";
import { afterEach, beforeEach, mock, test } from "node:test";
import { createApi, request } from "../../web/static/net/api.js";
import { REQUEST_TIMEOUT_MS } from "../../web/static/net/retry.js";
import { elapse, fakeServer, HANG, idle, OFFLINE } from "./fakes.mjs";

beforeEach(() => mock.timers.enable({ apis: ["setTimeout", "Date"] }));
afterEach(() => mock.timers.reset());

// An API on `answers` (one per attempt, the last one repeated), with what it said meanwhile.
function apiOn(answers) {
  const server = fakeServer(() => answers[Math.min(server.requests.length, answers.length) - 1]);
  const said = [];
  const api = createApi({
    fetch: server.fetch,
    onRetrying: (seconds) => said.push(seconds),
    onAnswered: () => said.push("answered"),
  });
  return { api, server, said };
}

// Settles `promise` into {value} or {error}, to look at without awaiting it.
function watch(promise) {
  const outcome = {};
  promise.then((value) => (outcome.value = value)).catch((error) => (outcome.error = error));
  return outcome;
}

test("a request that gets no answer is aborted after 15 s", async () => {
  const server = fakeServer(() => HANG);
  const outcome = watch(request(server.fetch, "/api/x"));
  await elapse(mock, REQUEST_TIMEOUT_MS - 100);
  assert.deepEqual(outcome, {});
  await elapse(mock, 100);
  assert.deepEqual(outcome, { value: null });
});

test("the API's JSON: the headers sent, the reply's body, null for 204", async () => {
  const { api, server, said } = apiOn([{ status: 200, json: { token: "tok" } }]);
  assert.deepEqual(await api("/api/e/demo/participants", { method: "POST", body: "{}" }), {
    token: "tok",
  });
  assert.deepEqual(server.requests[0].headers, { "Content-Type": "application/json" });
  assert.deepEqual(said, ["answered"]);
  assert.equal(await apiOn([{ status: 204 }]).api("/api/x"), null);
});

test("a hung request is tried again after its timeout and the first backoff", async () => {
  const { api, server, said } = apiOn([HANG, { status: 200, json: { ok: 1 } }]);
  const outcome = watch(api("/api/participants/tok"));
  await elapse(mock, REQUEST_TIMEOUT_MS);
  assert.deepEqual(said, [1]); // "trying again in 1 s"
  assert.equal(server.requests.length, 1);
  await elapse(mock, 250);
  assert.equal(server.requests.length, 2);
  assert.deepEqual(outcome, { value: { ok: 1 } });
  assert.deepEqual(said, [1, "answered"]);
});

test("no connection: tried again after 250, 500, 1000 ms (the outbox's backoff)", async () => {
  const started = Date.now();
  const times = [];
  const answers = [OFFLINE, OFFLINE, OFFLINE, { status: 200, json: {} }];
  const server = fakeServer(() => (times.push(Date.now() - started), answers[times.length - 1]));
  const outcome = watch(createApi({ fetch: server.fetch })("/api/x"));
  await elapse(mock, 2000, 10);
  assert.deepEqual(times, [0, 250, 750, 1750]);
  assert.deepEqual(outcome, { value: {} });
});

test("a busy server's 503 with Retry-After is waited out, and the page says how long", async () => {
  const busy = { status: 503, json: { detail: "busy" }, headers: { "Retry-After": "3" } };
  const { api, server, said } = apiOn([busy, { status: 200, json: { next_index: 2 } }]);
  const outcome = watch(api("/api/participants/tok"));
  await idle();
  assert.deepEqual(said, [3]);
  await elapse(mock, 2950);
  assert.equal(server.requests.length, 1, "not before the 3 s the server asked for");
  await elapse(mock, 50);
  assert.equal(server.requests.length, 2);
  assert.deepEqual(outcome, { value: { next_index: 2 } });
});

test("a refusal throws its status and the server's reason, untried again", async () => {
  const invalid = { detail: [{ msg: "Input should be less than or equal to 5" }] };
  const { api, server } = apiOn([{ status: 422, json: invalid }]);
  await assert.rejects(api("/api/participants/tok/answers"), {
    status: 422,
    message: "Input should be less than or equal to 5",
  });
  assert.equal(server.requests.length, 1);
  const closed = apiOn([{ status: 403, json: { detail: "The study is closed." } }]);
  await assert.rejects(closed.api("/api/e/demo/participants"), {
    status: 403,
    message: "The study is closed.",
  });
  const page = apiOn([{ status: 404, text: "<html>Not Found</html>" }]);
  await assert.rejects(page.api("/api/x"), { status: 404, message: "HTTP 404" });
});
