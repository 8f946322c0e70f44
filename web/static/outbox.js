// The outbox: every response and event waits in localStorage until the server acknowledges it,
// so a reload, a lost network or a restarted server loses nothing. Items are sent one at a time,
// in order, with backoff; the server deduplicates retries by their idempotency key.

import { storage } from "./storage.js";

const MAX_BACKOFF_MS = 8000;

export class Outbox {
  constructor(key, onChange = () => {}) {
    this.key = key;
    this.onChange = onChange;
    this.items = JSON.parse(storage.getItem(key) || "[]");
    this.flushing = null;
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

  flush() {
    if (!this.flushing) {
      this.flushing = this.drain().finally(() => {
        this.flushing = null;
      });
    }
    return this.flushing;
  }

  async drain() {
    let backoff = 250;
    while (this.items.length) {
      const item = this.items[0];
      const outcome = await send(item);
      if (outcome === "retry") {
        await new Promise((resolve) => setTimeout(resolve, backoff));
        backoff = Math.min(backoff * 2, MAX_BACKOFF_MS);
        continue;
      }
      if (outcome !== "ok") this.rejected.push({ item, outcome });
      this.items.shift();
      this.save();
      backoff = 250;
    }
  }
}

async function send(item) {
  let reply;
  try {
    reply = await fetch(item.url, {
      method: "POST",
      headers: { "Content-Type": "application/json" },
      body: JSON.stringify(item.body),
    });
  } catch {
    return "retry"; // offline or the server is down: keep it and try again
  }
  if (reply.ok) return "ok";
  if (reply.status >= 500 || reply.status === 429 || reply.status === 408) return "retry";
  // A 4xx will never succeed; keep its reason for the console and drop it.
  const reason = await reply.text();
  console.warn("perceptlab: the server refused", item, reason);
  return reason;
}
