// The API client: one request with a timeout (`request`, which the outbox sends its items with),
// and the page's JSON calls (`createApi`), which retry what may succeed later (no connection, a
// timeout, 5xx, a busy server's 503 with Retry-After) on the policy of retry.js, and throw an
// error with the status and the server's reason on a refusal.

import { Backoff, isTransient, REQUEST_TIMEOUT_MS, retryWait, sleep } from "./retry.js";

export const JSON_HEADERS = { "Content-Type": "application/json" };

// The reply, or null when none came: offline, the server is down, or no answer within
// `timeoutMs` (the request is then aborted).
export async function request(fetch, url, options = {}, timeoutMs = REQUEST_TIMEOUT_MS) {
  const abort = new AbortController();
  const timer = setTimeout(() => abort.abort(), timeoutMs);
  try {
    return await fetch(url, { ...options, signal: abort.signal });
  } catch {
    return null;
  } finally {
    clearTimeout(timer);
  }
}

// The server's reason, from the API's JSON error ({"detail": [{"msg": ...}]}) or any other body.
export async function refusalMessage(reply) {
  const text = await reply.text().catch(() => "");
  try {
    const detail = JSON.parse(text).detail;
    if (typeof detail === "string") return detail;
    if (detail?.[0]?.msg) return detail[0].msg;
  } catch {
    // not JSON: a proxy's or a server's plain error page
  }
  return `HTTP ${reply.status}`;
}

// An error for a refused request: its message is the server's reason, `status` the HTTP status.
export async function refusal(reply) {
  const error = new Error(await refusalMessage(reply));
  error.status = reply.status;
  return error;
}

// `api(path, options)` resolves to the reply's JSON (null for 204). While it retries it calls
// `onRetrying(seconds)` with the wait before the next attempt; `onAnswered()` once it succeeds.
export function createApi({
  fetch,
  onRetrying = () => {},
  onAnswered = () => {},
  timeoutMs = REQUEST_TIMEOUT_MS,
}) {
  return async function api(path, options = {}) {
    const backoff = new Backoff();
    for (;;) {
      const reply = await request(fetch, path, { headers: JSON_HEADERS, ...options }, timeoutMs);
      if (reply?.ok) {
        onAnswered();
        return reply.status === 204 ? null : reply.json();
      }
      if (reply && !isTransient(reply.status)) throw await refusal(reply);
      const [wait] = retryWait(reply, backoff.ms);
      backoff.grow();
      onRetrying(Math.ceil(wait / 1000));
      await sleep(wait);
    }
  };
}
