// The dashboard's pictures (web/static/dashboard/): what each says in words and draws, from a
// poll's rows and quality figures; the counts and the overview's line; one time format.

import assert from "node:assert/strict";
import { test } from "node:test";
import { counts, lastActivity } from "../../web/static/dashboard/counts.js";
import { figure } from "../../web/static/dashboard/figure.js";
import { ago, when } from "../../web/static/dashboard/format.js";
import { overviewOf } from "../../web/static/dashboard/overview.js";
import {
  catchFailures,
  dropout,
  heldBack,
  pictures,
  progress,
  quotas,
  responseTimes,
  straightLining,
} from "../../web/static/dashboard/pictures.js";
import { bars, columns, escape, steps } from "../../web/static/dashboard/svg.js";

const row = (participant, fields = {}) => ({
  participant,
  pilot: false,
  between: { character: "SD" },
  started_at: "2026-12-24T10:00:00Z",
  last_seen_at: null,
  completed_at: null,
  withdrawn_at: null,
  status: "in_progress",
  answered: 0,
  trials: 4,
  excluded: false,
  decision: null,
  held: "",
  ...fields,
});

const done = (participant, at, fields = {}) =>
  row(participant, { status: "completed", completed_at: at, answered: 4, ...fields });

const quality = {
  rt: { bin_ms: 250, max_ms: 1000, counts: [1, 4, 2, 0, 3] },
  clip_ms: 600,
  spread: { 1: 0, 2: 1.2, 3: 0.4 },
  catch: { trials: 2, failed: { 1: 2, 2: 0, 3: 1 } },
  cells: [
    { between: { character: "SD" }, quota: 3 },
    { between: { character: "KB" }, quota: 3 },
  ],
  target: 6,
};

test("one time format: ISO 8601 in UTC, to the second", () => {
  assert.equal(when("2026-12-24T20:01:42.123Z"), "2026-12-24 20:01:42");
  assert.equal(when(null), "");
  assert.equal(ago("2026-12-24T10:00:00Z", Date.parse("2026-12-24T10:00:30Z")), "30 s ago");
});

test("counts come from the rows, pilots apart, held only until included", () => {
  const rows = [
    done(1, "2026-12-24T10:05:00Z", { excluded: true }),
    done(2, "2026-12-24T10:06:00Z", { held: "too fast" }),
    done(3, "2026-12-24T10:07:00Z", { held: "too fast", decision: "include" }),
    row(4, { status: "dropped", answered: 1 }),
    row(5, { pilot: true, excluded: true }),
  ];
  assert.deepEqual(counts(rows), {
    started: 4,
    completed: 3,
    in_progress: 0,
    dropped: 1,
    excluded: 1,
    held: 1,
    pilots: 1,
  });
  assert.equal(lastActivity(rows), "2026-12-24T10:07:00Z");
});

test("progress over time: the running total of completions, against the target", () => {
  const rows = [done(2, "2026-12-24T10:09:00Z"), done(1, "2026-12-24T10:05:00Z"), row(3)];
  const shown = progress(rows, 6, Date.parse("2026-12-24T10:10:00Z"));
  assert.equal(shown.summary, "2 of 6 wanted completed; the latest at 2026-12-24 10:09:00.");
  assert.deepEqual(shown.body, [
    ["2026-12-24 10:05:00", 1],
    ["2026-12-24 10:09:00", 2],
  ]);
  assert.match(shown.svg, /6 wanted/);
  assert.match(shown.svg, /<path d="M10 116 H/); // starts at 0 on the left
});

test("cells against their quota: every declared cell, even an empty one", () => {
  const shown = quotas([done(1, "2026-12-24T10:05:00Z")], quality.cells);
  assert.equal(shown.summary, "Completed per cell: character=SD: 1 of 3; character=KB: 0 of 3.");
  assert.equal((shown.svg.match(/stroke="#a1260d"/g) ?? []).length, 2); // a quota mark each
  assert.match(shown.svg, />1\/3</);
});

test("drop-outs by the trial they left at", () => {
  const rows = [
    row(1, { status: "dropped", answered: 2 }),
    row(2, { status: "dropped", answered: 2 }),
    row(3, { withdrawn_at: "2026-12-24T10:01:00Z", answered: 0 }),
    done(4, "2026-12-24T10:05:00Z"),
  ];
  const shown = dropout(rows);
  assert.equal(shown.summary, "3 sessions left before finishing; most (2) at trial 3.");
  assert.deepEqual(shown.body, [
    [1, 1],
    [3, 2],
  ]);
  assert.equal(
    dropout([done(1, "2026-12-24T10:05:00Z")]).summary,
    "No session has dropped out or withdrawn.",
  );
});

test("response times binned, the clips' length marked", () => {
  const shown = responseTimes(quality);
  assert.equal(shown.summary, "10 answers; half within 500 ms; the clips play for 0.6 s (median).");
  assert.deepEqual(shown.body.at(-1), ["1000 ms or more", 3]);
  assert.match(shown.svg, /clip length/);
  assert.equal((shown.svg.match(/<rect /g) ?? []).length, 5);
});

test("straight-lining and catch failures name the sessions", () => {
  const flat = straightLining(quality);
  assert.equal(flat.summary, "1 session of 3 gave the same rating on every trial (participant 1).");
  const caught = catchFailures(quality);
  assert.equal(caught.summary, "2 sessions of 3 failed at least one of 2 catch trials.");
  assert.equal(
    catchFailures({ catch: { trials: 0, failed: {} } }).summary,
    "The design has no catch trials.",
  );
});

test("sessions held back, by reason", () => {
  const rows = [
    done(1, "2026-12-24T10:05:00Z", { held: "straight-lining" }),
    done(2, "2026-12-24T10:05:00Z", { held: "straight-lining" }),
    done(3, "2026-12-24T10:05:00Z", { held: "straight-lining", decision: "include" }),
  ];
  assert.equal(heldBack(rows).summary, "2 sessions held back: 2 straight-lining.");
  assert.deepEqual(heldBack(rows).body, [
    [1, "straight-lining"],
    [2, "straight-lining"],
  ]);
});

test("a figure: caption, hidden SVG, summary and a table for screen readers, text escaped", () => {
  const shown = figure({
    name: "held",
    title: "A <b>title</b>",
    summary: "one & two",
    head: ["who"],
    body: [["<script>"]],
    svg: bars([{ label: "<x>", value: 1, limit: null }]),
  });
  assert.match(shown, /<figcaption>A &lt;b&gt;title&lt;\/b&gt;<\/figcaption>/);
  assert.match(shown, /<svg class="chart"[^>]* aria-hidden="true"/);
  assert.match(shown, /<p class="summary">one &amp; two<\/p>/);
  assert.match(shown, /<table class="visually-hidden"><caption>/);
  assert.match(shown, /<td>&lt;script&gt;<\/td>/);
  assert.ok(!shown.includes("<x>"));
  assert.equal(escape(`"'`), "&quot;&#39;");
});

test("bars scale to the largest value or limit; columns and steps stay in the frame", () => {
  const drawn = bars([
    { label: "a", value: 5, limit: 10 },
    { label: "b", value: 10, limit: null },
  ]);
  const widths = [
    ...drawn.matchAll(/fill="#1f5fbf"[^>]*|width="([\d.]+)" height="14" fill="#1f5fbf"/g),
  ]
    .map((m) => Number(m[1]))
    .filter(Boolean);
  assert.deepEqual(widths, [135, 270]); // half of the 270 px span, then all of it
  for (const svg of [columns([0, 0, 0], ["a", "b", "c"]), steps([], { from: 0, to: 0 })]) {
    assert.ok(!/NaN|Infinity/.test(svg), svg);
  }
});

test("the overview's line and every picture from one reply", () => {
  const reply = { rows: [done(1, "2026-12-24T10:05:00Z"), row(2)], quality, recruiting: "open" };
  const line = overviewOf(reply);
  assert.equal(line.completed, "1/6");
  assert.equal(line.cells, "character=SD 1/3 · character=KB 0/3");
  assert.equal(line.last, "2026-12-24 10:05:00");
  assert.match(line.bar, /width="20"/); // 1 of 6 of 120 px
  const names = pictures(reply, Date.parse("2026-12-24T10:10:00Z")).map((p) => p.name);
  assert.deepEqual(names, ["progress", "cells", "dropout", "rt", "spread", "catch", "held"]);
});

test("a study that wants no number shows its count alone, with no bar and no goal line", () => {
  const reply = { rows: [done(1, "2026-12-24T10:05:00Z")], quality: { ...quality, target: null } };
  const line = overviewOf(reply);
  assert.equal(line.completed, "1");
  assert.equal(line.bar, "");
  const drawn = progress(reply.rows, null, Date.parse("2026-12-24T10:10:00Z"));
  assert.equal(drawn.summary, "1 completed; the latest at 2026-12-24 10:05:00.");
  assert.ok(!drawn.svg.includes("wanted"), drawn.svg);
});
