// The one retry policy (retry.js) that the API client and the outbox share.

import assert from "node:assert/strict";
import { afterEach, beforeEach, mock, test } from "node:test";
import {
  Backoff,
  FIRST_BACKOFF_MS,
  isTransient,
  MAX_BACKOFF_MS,
  MAX_RETRY_AFTER_MS,
  retryWait,
} from "../../web/static/net/retry.js";

const withRetryAfter = (value) => ({
  headers: { get: (name) => (name === "Retry-After" ? value : null) },
});

beforeEach(() => mock.timers.enable({ apis: ["Date"], now: Date.parse("2024-05-01T12:00:00Z") }));
afterEach(() => mock.timers.reset());

test("server failures, a busy server and timeouts are worth retrying; refusals are not", () => {
  for (const status of [500, 502, 503, 504, 408, 429]) assert.equal(isTransient(status), true);
  for (const status of [400, 401, 403, 404, 409, 422]) assert.equal(isTransient(status), false);
});

test("the backoff doubles from 250 ms up to 8 s, and starts again after a reset", () => {
  const backoff = new Backoff();
  const waits = [];
  for (let attempt = 0; attempt < 8; attempt += 1) {
    waits.push(backoff.ms);
    backoff.grow();
  }
  assert.deepEqual(waits, [250, 500, 1000, 2000, 4000, 8000, 8000, 8000]);
  assert.equal(FIRST_BACKOFF_MS, 250);
  assert.equal(MAX_BACKOFF_MS, 8000);
  backoff.reset();
  assert.equal(backoff.ms, 250);
});

test("Retry-After in seconds or as an HTTP date is waited, at most two minutes", () => {
  assert.deepEqual(retryWait(withRetryAfter("3"), 250), [3000, true]);
  assert.deepEqual(retryWait(withRetryAfter("Wed, 01 May 2024 12:00:05 GMT"), 250), [5000, true]);
  assert.deepEqual(retryWait(withRetryAfter("3600"), 250), [MAX_RETRY_AFTER_MS, true]);
});

test("without a usable Retry-After (or without a reply) the backoff is waited", () => {
  assert.deepEqual(retryWait(null, 500), [500, false]);
  assert.deepEqual(retryWait(withRetryAfter(null), 500), [500, false]);
  assert.deepEqual(retryWait(withRetryAfter("Wed, 01 May 2024 11:00:00 GMT"), 500), [500, false]);
});
