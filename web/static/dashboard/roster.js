// A study's participant table: one row per session, as the roster's reply gives them.

import { isHeld } from "./counts.js";
import { ago, cellName, when } from "./format.js";

function cell(text, className = "") {
  const td = document.createElement("td");
  td.textContent = text ?? "";
  if (className) td.className = className;
  return td;
}

// The number links to the participant's own page (ratings by condition, rt, flags).
function numberCell(row) {
  if (!row.participant_url) return cell(row.participant);
  const td = cell("");
  const link = document.createElement("a");
  link.href = row.participant_url;
  link.textContent = row.participant;
  td.append(link);
  return td;
}

// A time breaks between its date and its clock, never inside the date.
function time(iso, className = "") {
  const td = cell("", `time ${className}`.trim());
  const [date, clock] = when(iso).split(" ");
  if (!iso) return td;
  const day = document.createElement("span");
  day.className = "date";
  day.textContent = date;
  td.append(day, ` ${clock}`);
  return td;
}

export function analysis(row) {
  const decided = row.decision ? ` (${row.decision}d: ${row.decision_reason})` : "";
  const reason = row.exclusion_reason;
  if (row.excluded) return reason.startsWith("excluded") ? reason : `excluded: ${reason}`;
  return `kept${decided}`;
}

export function rowOf(row) {
  const tr = document.createElement("tr");
  tr.dataset.participant = row.participant;
  tr.className = `participant status-${row.status}${row.excluded ? " excluded" : ""}`;
  const others = Object.entries(row.panel)
    .map(([k, v]) => `${k}=${v}`)
    .join(" ");
  tr.append(
    numberCell(row),
    cell(row.version),
    cell(cellName(row.between)),
    cell([row.panel_id, others].filter(Boolean).join(" ")),
    time(row.started_at),
    cell(ago(row.last_seen_at), "last-seen"),
    cell(`${row.answered}/${row.trials}`, "progress"),
    cell(row.status.replace("_", " "), "state"),
    time(row.completed_at, "completed"),
    time(row.withdrawn_at),
    cell(analysis(row), "analysis"),
    // A code the design's quality rules held back was not shown: say why instead.
    cell(isHeld(row) ? `held back: ${row.held}` : row.completion_code, "completion-code"),
  );
  return tr;
}
