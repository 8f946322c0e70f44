// The dashboard's live participant tables. Each experiment polls its rows every POLL_MS
// (GET /admin/e/{slug}/participants?since=STAMP): a plain request any proxy passes and any
// instance on the database answers alike; while nothing changed the answer is the stamp alone.
// The dashboard's forms (recruiting, decisions, reload) are sent from here with the page's CSRF
// token, and the tables refresh at once; without this script they post as plain forms.
const POLL_MS = 2000;
const csrf = document.querySelector("main").dataset.csrf;

function cell(text, className = "") {
  const td = document.createElement("td");
  td.textContent = text ?? "";
  if (className) td.className = className;
  return td;
}

function clock(iso) {
  return iso ? iso.slice(11, 19) : "";
}

function ago(iso) {
  if (!iso) return "never";
  const seconds = Math.max(0, Math.round((Date.now() - Date.parse(iso)) / 1000));
  if (seconds < 90) return `${seconds} s ago`;
  if (seconds < 5400) return `${Math.round(seconds / 60)} min ago`;
  return `${Math.round(seconds / 3600)} h ago`;
}

function analysis(row) {
  const decided = row.decision ? ` (${row.decision}d: ${row.decision_reason})` : "";
  const reason = row.exclusion_reason;
  if (row.excluded) return reason.startsWith("excluded") ? reason : `excluded: ${reason}`;
  return `kept${decided}`;
}

const held = (row) => Boolean(row.held) && row.decision !== "include";

function rowOf(row) {
  const tr = document.createElement("tr");
  tr.dataset.participant = row.participant;
  tr.className = `participant status-${row.status}${row.excluded ? " excluded" : ""}`;
  const between =
    Object.entries(row.between)
      .map(([k, v]) => `${k}=${v}`)
      .join(", ") || "all";
  const others = Object.entries(row.panel)
    .map(([k, v]) => `${k}=${v}`)
    .join(" ");
  tr.append(
    cell(row.participant),
    cell(row.version),
    cell(between),
    cell([row.panel_id, others].filter(Boolean).join(" ")),
    cell(clock(row.started_at)),
    cell(ago(row.last_seen_at), "last-seen"),
    cell(`${row.answered}/${row.trials}`, "progress"),
    cell(row.status.replace("_", " "), "state"),
    cell(clock(row.completed_at), "completed"),
    cell(clock(row.withdrawn_at)),
    cell(analysis(row), "analysis"),
    // A code the design's quality rules held back was not shown: say why instead.
    cell(held(row) ? `held back: ${row.held}` : row.completion_code, "completion-code"),
  );
  return tr;
}

function render(section, reply) {
  for (const kind of ["participants", "pilots"]) {
    const body = section.querySelector(`[data-rows="${kind}"] tbody`);
    const rows = reply.rows.filter((row) => row.pilot === (kind === "pilots"));
    body.replaceChildren(...rows.map(rowOf));
  }
  const state = section.querySelector('[data-name="recruiting"]');
  state.textContent = reply.recruiting;
  state.className = `recruiting recruiting-${reply.recruiting}`;
  for (const button of section.querySelectorAll(".recruiting-actions button")) {
    const to = { pause: "paused", resume: "open", close: "closed" }[button.value];
    button.disabled = reply.recruiting === to || (to === "paused" && reply.recruiting === "closed");
  }
}

async function poll(section) {
  const slug = section.dataset.slug;
  const since = section.dataset.stamp ? `?since=${encodeURIComponent(section.dataset.stamp)}` : "";
  try {
    const reply = await fetch(`/admin/e/${slug}/participants${since}`, {
      headers: { Accept: "application/json" },
    });
    const updated = section.querySelector('[data-name="updated"]');
    if (reply.status === 401) {
      updated.textContent = "the login has expired: log in again to see updates";
    } else if (reply.ok) {
      const data = await reply.json();
      if (!data.unchanged) render(section, data);
      section.dataset.stamp = data.stamp;
      updated.textContent = `updated ${new Date().toLocaleTimeString()}`;
    }
  } catch {
    // the server is away for a moment: the next poll tries again
  }
}

async function send(form, submitter) {
  const fields = new URLSearchParams(new FormData(form, submitter));
  const url = form.getAttribute("action"); // form.action is the control named "action", if any
  const reply = await fetch(url, {
    method: "POST",
    headers: { Accept: "application/json", "X-CSRF-Token": csrf },
    body: fields,
  });
  const note = form.querySelector(".hint");
  if (!reply.ok) {
    const body = await reply.json().catch(() => ({}));
    const message = body.detail?.[0]?.msg ?? `refused (${reply.status})`;
    if (note) note.textContent = message;
    return;
  }
  if (form.classList.contains("decision")) form.reset();
  if (url.endsWith("/reload")) return window.location.reload();
  const section = form.closest("section");
  if (section) {
    delete section.dataset.stamp;
    await poll(section);
  }
}

for (const form of document.querySelectorAll("form.action")) {
  form.addEventListener("submit", (event) => {
    event.preventDefault();
    send(form, event.submitter);
  });
}

const sections = [...document.querySelectorAll("section[data-slug]")];
const pollAll = () => Promise.all(sections.map(poll));
pollAll();
setInterval(pollAll, POLL_MS);
