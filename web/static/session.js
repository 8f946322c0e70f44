// A participant's session on this page: what every step of it shares. The server holds the
// schedule; this page only plays it (timeline.js), so a reload resumes where it stopped. The page
// runs on the participant's own design version: it starts with the config of the version being
// served, and switches to the session's version once the participant is known (a session started
// before the design was edited keeps its scale).
//
// Nothing here touches the browser on import: the page's `document`, `window`, `storage` and
// `fetch` are handed in (main.js hands the browser's).

import { createApi } from "./net/api.js";
import { ClipLoader } from "./trials/clips.js";
import { startHeartbeat } from "./net/heartbeat.js";
import { clientId, panelParams, randomId } from "./participant/identity.js";
import { t } from "./messages.js";
import { Outbox } from "./net/outbox.js";
import { answerRefused } from "./participant/recovery.js";
import { createScreens, showVersion } from "./screens.js";
import { studyStore } from "./participant/storage.js";
import { claimTab } from "./participant/tabs.js";
import { PLUGINS } from "./timeline.js";

export class Session {
  // `plugins`: the trial types by the config's `trial` (timeline.js); `clips`: the clip loader;
  // `heartbeat(token, over, session)`: tells the server the page is open.
  constructor({ config, document, window, storage, fetch, plugins, clips, heartbeat }) {
    Object.assign(this, { config, document, window, storage, fetch });
    this.plugins = plugins ?? PLUGINS;
    this.heartbeat = heartbeat ?? startHeartbeat;
    this.state = null; // the server's view of the session (GET /api/participants/{token})
    this.outbox = null;
    this.trial = null; // the trial on the screen
    this.position = 0; // the first trial this page has not answered
    this.abort = null; // stops the running trial
    this.stopped = false; // for good: another tab took over, or the session went on elsewhere
    this.settling = false; // an adaptive session waits for its answers to be stored
    this.tab = randomId();
    this.store = studyStore(storage, config.slug);
    this.urlParams = new URLSearchParams(window.location.search);
    this.panel = panelParams(config.panel_params, this.urlParams);
    this.screens = createScreens(document, this);
    this.api = createApi({
      fetch,
      onRetrying: (seconds) => this.screens.status(t("status.retrying", { seconds })),
      onAnswered: () => this.screens.status(""),
    });
    this.clips =
      clips ??
      new ClipLoader((url, reason, attempt) => {
        this.recordEvent("clip_failed", { url, reason, attempt });
      }, fetch);
  }

  $(id) {
    return this.document.getElementById(id);
  }

  // The screen on show (screens.js).
  get screen() {
    return this.document.body.dataset.screen;
  }

  clientId() {
    return clientId(this.config, this.panel, this.storage);
  }

  // The session as the server has it, on the version it started on; `started`: just started
  // by this page (no heartbeat before the interval's first).
  async useState(state, { started = false } = {}) {
    this.state = state;
    this.store.set(`token.${this.clientId()}`, state.token);
    if (state.version !== this.config.version) {
      this.applyConfig(await this.api(`/api/participants/${state.token}/config`));
    }
    if (!this.outbox) {
      this.outbox = new Outbox(this.store.key(`outbox.${state.token}`), {
        storage: this.storage,
        fetch: this.fetch,
        onChange: (change) => this.outboxChanged(change),
        onRefused: (refused) => answerRefused(this, refused),
      });
      this.position = this.nextIndex(state) ?? state.trials.length;
      claimTab(this, state.token);
      const over = () => this.stopped || ["done", "end"].includes(this.screen);
      this.heartbeat(state.token, over, this, { now: !started });
    }
    this.outbox.flush();
  }

  // The settings and texts of another version than the one the page was rendered with.
  applyConfig(next) {
    this.config = next;
    showVersion(this.document, next);
  }

  // The outbox's state on the page: its size for anyone watching, and a line when it cannot send.
  outboxChanged({ size, failures, waiting, refused }) {
    this.document.body.dataset.outbox = String(size);
    const responses = this.outbox?.items.filter((item) => item.kind === "response").length ?? 0;
    if (responses < (this.unsentResponses ?? 0)) this.screens.announce(t("trial.answer_stored"));
    this.unsentResponses = responses;
    if (refused || this.stopped) return;
    const stuck = failures >= 2 || waiting >= 2000; // not for one quick retry
    this.screens.status(stuck ? t("status.kept") : "");
  }

  // `holdMs`: the event may wait that long for its trial's answer to carry it (outbox.js).
  recordEvent(kind, detail = {}, trialIndex = this.trial?.index ?? null, holdMs = 0) {
    if (!this.state || this.stopped) return;
    const body = {
      kind,
      detail,
      trial_index: trialIndex,
      client_time: new Date().toISOString(),
    };
    this.outbox.push("event", `/api/participants/${this.state.token}/events`, body, { holdMs });
  }

  // The first trial still to do: what the server has, plus what waits in the outbox.
  nextIndex(state = this.state) {
    const pending = this.outbox?.lastResponseIndex() ?? null;
    if (pending === null) return state.completed ? null : state.next_index;
    const after = pending + 1;
    return after < state.trials.length ? after : null;
  }
}
