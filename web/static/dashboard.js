// The dashboard's live page. Each experiment polls its rows every POLL_MS
// (GET /admin/e/{slug}/participants?since=STAMP): a plain request any proxy passes and any
// instance on the database answers alike; while nothing changed the answer is the stamp alone.
// From each reply it redraws the study's table, the counts above it, its pictures and its line
// in the overview, so they all say the same. The dashboard's forms (recruiting, decisions,
// reload) are sent from here with the page's CSRF token, a decision is confirmed beside its form
// and the study refreshes at once; without this script they post as plain forms.
import { counts } from "./dashboard/counts.js";
import { figure } from "./dashboard/figure.js";
import { when } from "./dashboard/format.js";
import { renderOverview } from "./dashboard/overview.js";
import { pictures } from "./dashboard/pictures.js";
import { rowOf } from "./dashboard/roster.js";
import { escape } from "./dashboard/svg.js";

const POLL_MS = 2000;
const csrf = document.querySelector("main").dataset.csrf;

function renderCounts(section, rows) {
  const figures = counts(rows);
  for (const [name, value] of Object.entries(figures)) {
    for (const slot of section.querySelectorAll(`[data-count="${name}"]`)) {
      slot.textContent = value;
    }
  }
  const list = section.querySelector('[data-name="excluded-list"]');
  if (list) {
    const excluded = rows.filter((row) => row.excluded && !row.pilot);
    list.innerHTML = excluded
      .map((row) => `<li>participant ${row.participant}: ${escape(row.exclusion_reason)}</li>`)
      .join("");
  }
}

function render(section, reply) {
  for (const kind of ["participants", "pilots"]) {
    const body = section.querySelector(`[data-rows="${kind}"] tbody`);
    const rows = reply.rows.filter((row) => row.pilot === (kind === "pilots"));
    body.replaceChildren(...rows.map(rowOf));
  }
  renderCounts(section, reply.rows);
  const drawn = section.querySelector('[data-name="pictures"]');
  if (drawn && reply.quality) drawn.innerHTML = pictures(reply).map(figure).join("");
  if (reply.quality)
    renderOverview(document.getElementById(`overview-${section.dataset.slug}`), reply);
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
      updated.textContent = `updated ${when(new Date().toISOString())} UTC`;
    }
  } catch {
    // the server is away for a moment: the next poll tries again
  }
}

function saved(form, fields) {
  if (!form.classList.contains("decision")) return "";
  const verdict = fields.get("decision");
  const who = `participant ${fields.get("participant")}`;
  return verdict === "clear"
    ? `Saved: the rules decide on ${who} again.`
    : `Saved: ${who} ${verdict}d.`;
}

async function send(form, submitter) {
  const fields = new URLSearchParams(new FormData(form, submitter));
  const url = form.getAttribute("action"); // form.action is the control named "action", if any
  const note = form.querySelector('[role="status"]') ?? form.querySelector(".hint");
  const reply = await fetch(url, {
    method: "POST",
    headers: { Accept: "application/json", "X-CSRF-Token": csrf },
    body: fields,
  }).catch(() => null);
  if (!reply?.ok) {
    const body = reply ? await reply.json().catch(() => ({})) : {};
    const message = reply
      ? (body.detail?.[0]?.msg ?? `refused (${reply.status})`)
      : "the server did not answer: nothing was saved, try again";
    if (note) note.textContent = `Not saved: ${message}`;
    return;
  }
  if (url.endsWith("/reload")) return window.location.reload();
  const section = form.closest("section");
  if (section) {
    delete section.dataset.stamp;
    await poll(section);
  }
  if (note && form.classList.contains("decision")) note.textContent = saved(form, fields);
  if (form.classList.contains("decision")) form.reset();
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
