// What each of a study's pictures shows, worked out from one poll's reply (`rows`, and the
// `quality` figures of server/review/quality.py): the picture and its text equivalent.

import { cells, counted, counts, isHeld, left } from "./counts.js";
import { cellName, when } from "./format.js";
import { bars, columns, steps } from "./svg.js";

const plural = (n, one, many = `${one}s`) => `${n} ${n === 1 ? one : many}`;

export function progress(rows, target, now = Date.now()) {
  const done = counted(rows)
    .filter((row) => row.completed_at)
    .map((row) => row.completed_at)
    .sort();
  const starts = counted(rows).map((row) => Date.parse(row.started_at));
  const from = starts.length ? Math.min(...starts) : now;
  const points = done.map((at, i) => ({ t: Date.parse(at), n: i + 1 }));
  const latest = done.length ? `; the latest at ${when(done.at(-1))}` : "";
  return {
    name: "progress",
    title: "Completed sessions over time",
    summary:
      target == null
        ? `${done.length} completed${latest}.`
        : `${done.length} of ${target} wanted completed${latest}.`,
    head: ["completed at (UTC)", "completed so far"],
    body: done.map((at, i) => [when(at), i + 1]),
    svg: steps(points, {
      from,
      to: Math.max(now, from + 1),
      goal: target,
      first: when(new Date(from).toISOString()),
      last: "now",
    }),
  };
}

export function quotas(rows, declared) {
  const list = cells(rows, declared);
  const say = (c) => `${cellName(c.between)}: ${c.completed}${c.quota ? ` of ${c.quota}` : ""}`;
  return {
    name: "cells",
    title: "Completed per between cell, against its quota",
    summary: `Completed per cell: ${list.map(say).join("; ")}.`,
    head: ["cell", "completed", "quota"],
    body: list.map((c) => [cellName(c.between), c.completed, c.quota ?? "none"]),
    svg: bars(
      list.map((c) => ({ label: cellName(c.between), value: c.completed, limit: c.quota })),
    ),
  };
}

export function dropout(rows) {
  const gone = counted(rows).filter(left);
  const trials = Math.max(1, ...counted(rows).map((row) => row.trials));
  const at = Array.from({ length: trials }, () => 0);
  for (const row of gone) at[Math.min(row.answered, trials - 1)] += 1;
  const worst = at.indexOf(Math.max(...at));
  const summary = gone.length
    ? `${plural(gone.length, "session")} left before finishing; most (${at[worst]}) at trial ${worst + 1}.`
    : "No session has dropped out or withdrawn.";
  return {
    name: "dropout",
    title: "Drop-outs and withdrawals by the trial they left at",
    summary,
    head: ["trial", "sessions that left there"],
    body: at.map((n, i) => [i + 1, n]).filter(([, n]) => n > 0),
    svg: columns(
      at,
      at.map((_, i) => `trial ${i + 1}`),
    ),
  };
}

function median(counts, bin) {
  const total = counts.reduce((a, b) => a + b, 0);
  let seen = 0;
  for (const [i, n] of counts.entries()) {
    seen += n;
    if (seen * 2 >= total) return i * bin;
  }
  return 0;
}

export function responseTimes(quality) {
  const { bin_ms: bin, max_ms: max, counts: bins } = quality.rt;
  const total = bins.reduce((a, b) => a + b, 0);
  const range = (i) =>
    i === bins.length - 1 ? `${max} ms or more` : `${i * bin}–${(i + 1) * bin} ms`;
  const clip = quality.clip_ms;
  const clipText = clip ? `; the clips play for ${(clip / 1000).toFixed(1)} s (median)` : "";
  const typical = total ? `; half within ${median(bins, bin) + bin} ms` : "";
  return {
    name: "rt",
    title: "Response times of the main trials (from the clip's end), against the clips' length",
    summary: `${plural(total, "answer")}${typical}${clipText}.`,
    head: ["response time", "answers"],
    body: bins.map((n, i) => [range(i), n]),
    svg: columns(
      bins,
      bins.map((_, i) => (i === bins.length - 1 ? `≥${max / 1000} s` : `${(i * bin) / 1000} s`)),
      clip ? { mark: Math.min(bins.length, clip / bin), markLabel: "clip length" } : {},
    ),
  };
}

export function straightLining(quality) {
  const spread = Object.entries(quality.spread).map(([p, sd]) => [Number(p), sd]);
  const edges = [0, 0.5, 1, 1.5, 2, Infinity];
  const names = ["0 (same rating)", "up to 0.5", "0.5–1", "1–1.5", "1.5–2", "over 2"];
  const at = names.map(() => 0);
  for (const [, sd] of spread) at[sd === 0 ? 0 : edges.findIndex((edge) => sd <= edge)] += 1;
  const flat = spread.filter(([, sd]) => sd === 0).map(([p]) => p);
  return {
    name: "spread",
    title: "Straight-lining: each session's spread of ratings (SD over its main trials)",
    summary: flat.length
      ? `${plural(flat.length, "session")} of ${spread.length} gave the same rating on every trial (participant ${flat.join(", ")}).`
      : `None of ${plural(spread.length, "session")} gave the same rating on every trial.`,
    head: ["participant", "SD of ratings"],
    body: spread,
    svg: bars(names.map((label, i) => ({ label, value: at[i], limit: null }))),
  };
}

export function catchFailures(quality) {
  const { trials, failed } = quality.catch;
  const list = Object.entries(failed).map(([p, n]) => [Number(p), n]);
  const most = Math.max(0, ...list.map(([, n]) => n));
  const at = Array.from({ length: Math.max(trials, most) + 1 }, () => 0);
  for (const [, n] of list) at[n] += 1;
  const failing = list.filter(([, n]) => n > 0).length;
  return {
    name: "catch",
    title: "Catch trials failed per session",
    summary: trials
      ? `${plural(failing, "session")} of ${list.length} failed at least one of ${plural(trials, "catch trial")}.`
      : "The design has no catch trials.",
    head: ["participant", "catch trials failed"],
    body: list,
    svg: bars(
      at.map((n, i) => ({ label: `${plural(i, "failed", "failed")}`, value: n, limit: null })),
    ),
  };
}

export function heldBack(rows) {
  const held = counted(rows).filter(isHeld);
  const reasons = new Map();
  for (const row of held) reasons.set(row.held, (reasons.get(row.held) ?? 0) + 1);
  return {
    name: "held",
    title: "Sessions held back by the quality rules (their code not shown)",
    summary: held.length
      ? `${plural(held.length, "session")} held back: ${[...reasons].map(([r, n]) => `${n} ${r}`).join("; ")}.`
      : "No session is held back by the quality rules.",
    head: ["participant", "why"],
    body: held.map((row) => [row.participant, row.held]),
    svg: bars(
      [...reasons].map(([label, value]) => ({ label, value, limit: null })),
      {
        labelWidth: 260,
      },
    ),
  };
}

/** Every picture of a study, in the order the dashboard shows them. */
export function pictures(reply, now = Date.now()) {
  const quality = reply.quality;
  const list = [progress(reply.rows, quality.target, now), quotas(reply.rows, quality.cells)];
  list.push(dropout(reply.rows), responseTimes(quality), straightLining(quality));
  list.push(catchFailures(quality), heldBack(reply.rows));
  return list;
}

export { counts };
