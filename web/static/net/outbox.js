// The outbox: every response and event waits in localStorage until the server acknowledges it,
// so a reload, a lost network or a restarted server loses nothing. Items are sent one at a time,
// in order, on the page's one retry policy (retry.js: backoff, or the server's Retry-After when it
// is busy); the server deduplicates retries by their idempotency key.
//
// An answer the server refuses (a 4xx no retry can change) stops the queue there: the outbox
// keeps it and tells the page (`onRefused`), which decides what becomes of it and of the answers
// after it (`setAside` keeps them apart, unsent, and lets the queue go on). A refused event is
// only logged: events never change the course of the session.
//
// An event may be held (`push(..., { holdMs })`: the trial's `played` event) for its trial's
// answer to carry it (`events` in the answer's body): one request per trial instead of two. It
// waits in storage like every item, so a reload loses nothing: the next page sends it at once,
// as it does when no answer has come within `holdMs`, or when an answer of another trial comes.

import { JSON_HEADERS, refusalMessage, request } from "./api.js";
import { Backoff, isTransient, retryWait } from "./retry.js";

// At most this many held events ride on one answer (the server's limit); more go alone.
export const CARRIED_MAX = 8;

export class Outbox {
  // `storage` keeps the queue (localStorage, storage.js); `fetch` sends it.
  constructor(key, { storage, fetch, onChange = () => {}, onRefused = () => {} }) {
    this.key = key;
    this.storage = storage;
    this.fetch = fetch;
    this.onChange = onChange;
    this.onRefused = onRefused;
    this.items = JSON.parse(storage.getItem(key) || "[]");
    for (const item of this.items) delete item.heldUntil; // the page that held them is gone
    this.flushing = null;
    this.wake = null;
    this.failures = 0; // attempts in a row that did not reach the server or were not stored
    this.waiting = 0; // ms until the next attempt, while waiting
    this.refused = null; // {item, status, message} while a refused answer stops the queue
    this.stopped = false;
  }

  get size() {
    return this.items.length;
  }

  lastResponseIndex() {
    const responses = this.items.filter((item) => item.kind === "response");
    return responses.length ? responses[responses.length - 1].body.trial_index : null;
  }

  push(kind, url, body, { holdMs = 0 } = {}) {
    if (this.stopped) return Promise.resolve();
    const item = { kind, url, body: kind === "response" ? this.carrying(body) : body };
    if (holdMs > 0) item.heldUntil = Date.now() + holdMs;
    this.items.push(item);
    this.save();
    return this.flush();
  }

  // An answer's body with the held events of its trial in it, taken out of the queue; any other
  // held event is released (sent alone, ahead of the answer, as it was queued).
  carrying(body) {
    const held = this.items.filter((item) => item.heldUntil !== undefined);
    const own = held.filter((item) => item.body.trial_index === body.trial_index);
    for (const item of held) delete item.heldUntil;
    if (!own.length || own.length > CARRIED_MAX) return body;
    this.items = this.items.filter((item) => !own.includes(item));
    return { ...body, events: own.map((item) => item.body) };
  }

  save() {
    if (this.stopped) return; // another tab owns this session's outbox now
    this.storage.setItem(this.key, JSON.stringify(this.items));
    this.changed();
  }

  changed() {
    const { failures, waiting, refused } = this;
    this.onChange({ size: this.items.length, failures, waiting, refused });
  }

  // Send what waits, the held events too, without waiting for answers to carry them: before
  // the session ends (withdrawal, completion) or waits for the server.
  release() {
    for (const item of this.items) delete item.heldUntil;
    return this.flush();
  }

  // Send what waits. While a retry is waiting out our own backoff, a flush (the browser is back
  // online, or a new answer was pushed) retries at once instead of up to 8 s later; a wait the
  // server asked for (Retry-After) is kept. Resolves once the queue is empty, stopped by a
  // refused answer, or stopped for good.
  flush() {
    if (this.stopped || this.refused) return Promise.resolve();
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
    const backoff = new Backoff();
    while (this.items.length && !this.stopped && !this.refused) {
      const item = this.items[0];
      if (item.heldUntil !== undefined) {
        // Woken by a push (its answer may have taken it along) or a flush: look again.
        const wait = item.heldUntil - Date.now();
        const woken = wait > 0 && (await this.sleep(wait, true));
        if (!woken) delete item.heldUntil; // its time is up: sent alone
        if (this.stopped) return;
        continue;
      }
      const outcome = await send(this.fetch, item);
      if (this.stopped) return;
      if (outcome.wait !== undefined) {
        this.failures += 1;
        const [ms, asked] = retryWait(outcome.reply, backoff.ms);
        this.waiting = ms;
        this.changed();
        const woken = await this.sleep(ms, !asked);
        this.waiting = 0;
        if (woken) backoff.reset();
        else backoff.grow();
        continue;
      }
      this.failures = 0;
      backoff.reset();
      if (outcome.refused && item.kind === "response" && item.body.events?.length) {
        // The events it carried are not refused with it (a play happened): sent alone first,
        // then the answer again without them, so the server knows the plays before the page
        // asks it how the session stands.
        const { events, ...body } = item.body;
        const url = item.url.replace(/\/responses$/, "/events");
        const alone = events.map((event) => ({ kind: "event", url, body: event }));
        this.items.splice(0, 1, ...alone, { ...item, body });
        this.save();
        continue;
      }
      if (outcome.refused && item.kind === "response") {
        this.refused = { item, status: outcome.status, message: outcome.message };
        this.changed();
        this.onRefused(this.refused);
        return;
      }
      if (outcome.refused) console.warn("perceptlab: the server refused", item, outcome.message);
      this.items.shift();
      this.save();
    }
  }

  // Take the queued items that `predicate` picks out of the queue (a refused answer and those
  // after it), keep them in storage beside it, unsent, and let the queue go on. Returns them.
  setAside(predicate) {
    const taken = this.items.filter(predicate);
    this.items = this.items.filter((item) => !predicate(item));
    if (!this.stopped && taken.length) {
      const kept = JSON.parse(this.storage.getItem(`${this.key}.refused`) || "[]");
      this.storage.setItem(`${this.key}.refused`, JSON.stringify([...kept, ...taken]));
    }
    this.refused = null;
    this.save();
    return taken;
  }

  // For good: another tab took over this session, or the session is over.
  stop() {
    this.stopped = true;
    if (this.wake) this.wake();
  }

  // Resolves true when woken by flush() (if `wakeable`), false when the time is up.
  sleep(ms, wakeable) {
    return new Promise((resolve) => {
      const timer = setTimeout(() => {
        this.wake = null;
        resolve(false);
      }, ms);
      this.wake = () => {
        if (!wakeable && !this.stopped) return;
        clearTimeout(timer);
        this.wake = null;
        resolve(true);
      };
    });
  }
}

// {} when stored; {wait, reply} to try again; {refused, status, message} when no retry can help.
async function send(fetch, item) {
  const reply = await request(fetch, item.url, {
    method: "POST",
    headers: JSON_HEADERS,
    body: JSON.stringify(item.body),
  });
  if (!reply) return { wait: true, reply: null }; // offline, timed out or the server is down
  if (reply.ok) return {};
  if (isTransient(reply.status)) return { wait: true, reply };
  return { refused: true, status: reply.status, message: await refusalMessage(reply) };
}
