// The outbox: every response and event waits in localStorage until the server acknowledges it,
// so a reload, a lost network or a restarted server loses nothing. Items are sent one at a time,
// in order, with backoff; the server deduplicates retries by their idempotency key.

import { storage } from "./storage.js";

const FIRST_BACKOFF_MS = 250;
const MAX_BACKOFF_MS = 8000;
// A request the network swallowed (a dropped link, not a refused one) must not stall the queue.
const REQUEST_TIMEOUT_MS = 15000;

export class Outbox {
  constructor(key, onChange = () => {}) {
    this.key = key;
    this.onChange = onChange;
    this.items = JSON.parse(storage.getItem(key) || "[]");
    this.flushing = null;
    this.wake = null;
    this.rejected = [];
  }

  get size() {
    return this.items.length;
  }

  lastResponseIndex() {
    const responses = this.items.filter((item) => item.kind === "response");
    return responses.length ? responses[responses.length - 1].body.trial_index : null;
  }

  push(kind, url, body) {
    this.items.push({ kind, url, body });
    this.save();
    return this.flush();
  }

  save() {
    storage.setItem(this.key, JSON.stringify(this.items));
    this.onChange(this.items.length);
  }

  // Send what waits. While a retry is waiting out its backoff, a flush (the browser is back
  // online, or a new answer was pushed) retries at once instead of up to 8 s later.
  flush() {
    if (this.flushing) {
      if (this.wake) this.wake();
      return this.flushing;
    }
    this.flushing = this.drain().finally(() => {
      this.flushing = null;
    });
    return this.flushing;
  }

  async drain() {
    let backoff = FIRST_BACKOFF_MS;
    while (this.items.length) {
      const item = this.items[0];
      const outcome = await send(item);
      if (outcome === "retry") {
        const woken = await this.sleep(backoff);
        backoff = woken ? FIRST_BACKOFF_MS : Math.min(backoff * 2, MAX_BACKOFF_MS);
        continue;
      }
      if (outcome !== "ok") this.rejected.push({ item, outcome });
      this.items.shift();
      this.save();
      backoff = FIRST_BACKOFF_MS;
    }
  }

  // Resolves true when woken by flush(), false when the time is up.
  sleep(ms) {
    return new Promise((resolve) => {
      const timer = setTimeout(() => {
        this.wake = null;
        resolve(false);
      }, ms);
      this.wake = () => {
        clearTimeout(timer);
        this.wake = null;
        resolve(true);
      };
    });
  }
}

async function send(item) {
  let reply;
  const abort = new AbortController();
  const timer = setTimeout(() => abort.abort(), REQUEST_TIMEOUT_MS);
  try {
    reply = await fetch(item.url, {
      method: "POST",
      headers: { "Content-Type": "application/json" },
      body: JSON.stringify(item.body),
      signal: abort.signal,
    });
  } catch {
    return "retry"; // offline, timed out or the server is down: keep it and try again
  } finally {
    clearTimeout(timer);
  }
  if (reply.ok) return "ok";
  if (reply.status >= 500 || reply.status === 429 || reply.status === 408) return "retry";
  // A 4xx will never succeed; keep its reason for the console and drop it.
  const reason = await reply.text();
  console.warn("perceptlab: the server refused", item, reason);
  return reason;
}
