// The one retry policy of the page, for the API client (api.js) and the outbox (outbox.js) alike:
// what is worth trying again, how long to wait before the next attempt (the server's Retry-After
// when it gives one, else a backoff doubling from 250 ms to 8 s), and how long one attempt may take.

export const FIRST_BACKOFF_MS = 250;
export const MAX_BACKOFF_MS = 8000;
export const MAX_RETRY_AFTER_MS = 120_000;
// A request the network swallowed (a dropped link, not a refused one) must not stall the page.
export const REQUEST_TIMEOUT_MS = 15000;

// Worth trying again later: the server failed, is busy (503), asked us to slow down (429), or the
// request timed out on its way (408).
export function isTransient(status) {
  return status >= 500 || status === 408 || status === 429;
}

// How long to wait before the next attempt: the server's Retry-After (seconds or an HTTP date),
// else `backoff`. Returns [milliseconds, whether the server asked for it].
export function retryWait(reply, backoff) {
  const header = reply?.headers.get("Retry-After");
  if (header) {
    const seconds = Number(header);
    const ms = Number.isFinite(seconds) ? seconds * 1000 : Date.parse(header) - Date.now();
    if (ms >= 0) return [Math.min(ms, MAX_RETRY_AFTER_MS), true];
  }
  return [backoff, false];
}

// The backoff between attempts in a row: `ms` now, doubled (up to the maximum) by `grow()`, back
// to the first by `reset()` (an attempt that reached the server, or a wait cut short on purpose).
export class Backoff {
  constructor() {
    this.ms = FIRST_BACKOFF_MS;
  }

  grow() {
    this.ms = Math.min(this.ms * 2, MAX_BACKOFF_MS);
  }

  reset() {
    this.ms = FIRST_BACKOFF_MS;
  }
}

export const sleep = (ms) => new Promise((resolve) => setTimeout(resolve, ms));
