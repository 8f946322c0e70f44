// The overview's line of one study, at the top of the dashboard: its recruiting state, a bar of
// completed against wanted, its cells against their quotas and when anything last happened.

import { cells, counts, lastActivity } from "./counts.js";
import { cellName, when } from "./format.js";
import { escape } from "./svg.js";

/** The completed-of-wanted bar: a 0–`target` scale, its text beside it (not in the SVG). */
export function meter(completed, target) {
  const share = target > 0 ? Math.min(1, completed / target) : 0;
  return (
    `<svg class="meter" viewBox="0 0 120 12" width="120" height="12" aria-hidden="true" focusable="false">` +
    `<rect width="120" height="12" rx="3" fill="#e6e9ee"/>` +
    `<rect width="${Math.round(share * 1200) / 10}" height="12" rx="3" fill="#1f5fbf"/></svg>`
  );
}

/** `{completed, target, bar, cells, last}`: the texts (and bar markup) of a study's line. */
export function overviewOf(reply) {
  const figures = counts(reply.rows);
  const target = reply.quality.target;
  const list = cells(reply.rows, reply.quality.cells);
  const say = (c) => `${cellName(c.between)} ${c.completed}${c.quota ? `/${c.quota}` : ""}`;
  return {
    completed: target == null ? `${figures.completed}` : `${figures.completed}/${target}`,
    bar: target == null ? "" : meter(figures.completed, target),
    cells: list.map(say).join(" · "),
    last: when(lastActivity(reply.rows)) || "nothing yet",
  };
}

export function renderOverview(line, reply) {
  if (!line) return;
  const view = overviewOf(reply);
  line.querySelector('[data-name="bar"]').innerHTML =
    `${view.bar}<span>${escape(view.completed)}</span>`;
  line.querySelector('[data-name="cells"]').textContent = view.cells;
  line.querySelector('[data-name="last"]').textContent = view.last;
  const state = line.querySelector('[data-name="recruiting"]');
  state.textContent = reply.recruiting;
  state.className = `recruiting recruiting-${reply.recruiting}`;
}
