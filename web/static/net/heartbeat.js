// While a session's page is open and visible it tells the server so, every 20 s and when it
// becomes visible again: the dashboard's "last seen" (server/participation/heartbeat.py). A beat
// that fails is not retried: the next one says the same. When the server asks the page to slow
// down (a 429 or 503 with Retry-After, read on the page's one policy in retry.js), no beat is sent
// until that time has passed.

import { retryWait } from "./retry.js";

export const INTERVAL_MS = 20_000;

// `now`: beat at once too (a resumed session's page); a session just started needs no beat
// before the interval's first, its start tells the server already.
export function startHeartbeat(token, over, { document, fetch }, { now = true } = {}) {
  let quietUntil = 0;
  const beat = () => {
    if (document.hidden || over() || Date.now() < quietUntil) return;
    fetch(`/api/participants/${token}/heartbeat`, { method: "POST" })
      .then((reply) => {
        const [ms, asked] = retryWait(reply, 0);
        if (!reply.ok && asked) quietUntil = Date.now() + ms;
      })
      .catch(() => {});
  };
  const timer = setInterval(() => (over() ? clearInterval(timer) : beat()), INTERVAL_MS);
  document.addEventListener("visibilitychange", beat);
  if (now) beat();
}
