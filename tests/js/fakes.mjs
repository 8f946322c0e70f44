// Small fakes of what the page's modules are handed: a server behind `fetch`, a window, and a
// session on the fake page (fake-dom.mjs) with a trial type that the test answers itself.

import { readFileSync } from "node:fs";
import { useMessages } from "../../web/static/messages.js";
import { Session } from "../../web/static/session.js";
import { memoryStorage } from "../../web/static/participant/storage.js";
import { fakePage } from "./fake-dom.mjs";

export const MESSAGES = JSON.parse(
  readFileSync(new URL("../../web/messages/en.json", import.meta.url), "utf-8"),
);
useMessages(MESSAGES);

// What a handler returns for a request that gets no reply: the network is down, or the request
// hangs until it is aborted.
export const OFFLINE = Symbol("offline");
export const HANG = Symbol("hang");

function reply({ status = 200, json = null, text = null, headers = {} }) {
  const named = Object.fromEntries(Object.entries(headers).map(([k, v]) => [k.toLowerCase(), v]));
  return {
    ok: status >= 200 && status < 300,
    status,
    headers: { get: (name) => named[name.toLowerCase()] ?? null },
    json: async () => json,
    text: async () => text ?? JSON.stringify(json),
  };
}

// `fetch` answered by `handler({method, url, body, headers})` with {status, json, text, headers}
// (or OFFLINE, HANG, or a promise of one); `requests` lists every request, as sent.
export function fakeServer(handler) {
  const requests = [];
  async function fetch(url, options = {}) {
    const body = options.body === undefined ? null : JSON.parse(options.body);
    const request = { method: options.method ?? "GET", url, body, headers: options.headers };
    requests.push(request);
    const answer = await handler(request);
    if (answer === OFFLINE) throw new TypeError("Failed to fetch");
    if (answer === HANG) {
      return new Promise((resolve, reject) => {
        options.signal?.addEventListener("abort", () => reject(new Error("aborted")));
      });
    }
    return reply(answer);
  }
  return { fetch, requests };
}

// The requests to `path` (by the end of their URL), optionally of one method.
export const sent = (server, path, method = null) =>
  server.requests.filter((r) => r.url.endsWith(path) && (!method || r.method === method));

export function fakeWindow(search = "") {
  const listeners = [];
  return {
    location: {
      search,
      assigned: [],
      assign(url) {
        this.assigned.push(url);
      },
    },
    listeners,
    addEventListener: (type, listener) => listeners.push([type, listener]),
    dispatch(type, event) {
      for (const [each, listener] of listeners) if (each === type) listener({ type, ...event });
    },
    matchMedia: () => ({ matches: false }),
  };
}

// Lets every pending promise and (real) immediate run: what the page does between two events.
export async function idle(turns = 20) {
  for (let turn = 0; turn < turns; turn += 1) await new Promise((done) => setImmediate(done));
}

// Fake time forward by `ms`, in steps, letting the page run between them.
export async function elapse(mock, ms, step = 50) {
  for (let passed = 0; passed < ms; passed += step) {
    await idle(3);
    mock.timers.tick(Math.min(step, ms - passed));
  }
  await idle();
}

// A trial type the test answers: each run is kept in `runs` ({params, answer(data), aborted}).
export function fakePlugin() {
  const runs = [];
  return {
    runs,
    info: { name: "fake", parameters: {}, data: {} },
    parameters: (trial) => ({ clip_url: trial.clip_url }),
    clipsOf: (trial) => [trial.clip_url],
    run(display, params, { signal }) {
      return new Promise((resolve) => {
        const run = { params, answer: (value) => resolve({ trial_index: params.index, value }) };
        run.aborted = false;
        signal.addEventListener("abort", () => {
          run.aborted = true;
          resolve(null);
        });
        runs.push(run);
      });
    },
  };
}

export function pageConfig(changes = {}) {
  return {
    slug: "demo",
    version: 1,
    scale: { type: "likert", points: 5, anchors: {}, question: "How natural?" },
    scales: null,
    trial: "rating",
    choice: null,
    playback: { self_initiated: true, start_key: "Space", replays: false, max_plays: 1 },
    practice_trials: 0,
    calibration: null,
    clip_width: 640,
    clip_height: 360,
    recruitment: "link",
    id_param: null,
    panel_params: [],
    preview: null,
    texts: {
      title: "Smiles",
      description: "Rate smiles.",
      consent_html: "<p>Consent</p>",
      instructions_html: "<p>Rate each clip.</p>",
      keys_html: "Press Space.",
      end_html: "<p>Thanks</p>",
    },
    withdrawal: "delete",
    no_consent_code: null,
    devices: ["desktop", "touch"],
    questions: [],
    language: "en",
    messages: MESSAGES,
    ...changes,
  };
}

// The session as the server has it: `trials` trials, the next one due `next_index`.
export function sessionState({ trials = 4, next_index = 0, ...changes } = {}) {
  return {
    token: "tok",
    version: 1,
    trials: Array.from({ length: trials }, (_, index) => ({
      index,
      clip_url: `/clips/${index}.mp4`,
      practice: false,
    })),
    next_index,
    completed: false,
    adaptive: false,
    calibration: null,
    ...changes,
  };
}

// A session on the fake page, its server answering with `handler` (GET /api/participants/tok is
// `state` unless the handler answers it).
export function fakeSession({ handler = () => undefined, config = {}, search = "" } = {}) {
  const document = fakePage();
  const window = fakeWindow(search);
  document.defaultView = window;
  const storage = memoryStorage();
  const plugin = fakePlugin();
  const server = fakeServer(async (request) => {
    const answer = await handler(request);
    if (answer !== undefined) return answer;
    return { status: request.method === "POST" ? 201 : 200, json: {} };
  });
  const session = new Session({
    config: pageConfig(config),
    document,
    window,
    storage,
    fetch: server.fetch,
    plugins: { rating: plugin, choice: plugin },
    clips: { prefetch() {}, load: async (url) => url, release() {} },
    heartbeat: () => {},
  });
  return { session, document, window, storage, plugin, server };
}
