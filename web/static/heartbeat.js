// While a session's page is open and visible it tells the server so, every 20 s and when it
// becomes visible again: the dashboard's "last seen" (server/study/heartbeat.py). A beat that
// fails is not retried: the next one says the same.
const INTERVAL_MS = 20_000;

export function startHeartbeat(token, over, { document, fetch }) {
  const beat = () => {
    if (document.hidden || over()) return;
    fetch(`/api/participants/${token}/heartbeat`, { method: "POST" }).catch(() => {});
  };
  const timer = setInterval(() => (over() ? clearInterval(timer) : beat()), INTERVAL_MS);
  document.addEventListener("visibilitychange", beat);
  beat();
}
