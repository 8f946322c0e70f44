// The dashboard's pictures, written as SVG by hand: three kinds (horizontal bars against a
// limit, columns of a histogram, a rising step line) are all it draws, and a few dozen lines
// each are less to pin, load and audit than a charting library. Every function returns markup
// built only from numbers and escaped text. The SVG is aria-hidden: each figure carries its text
// equivalent (a summary sentence and a visually hidden table) beside it (figure.js).

const WIDTH = 480;
const INK = "#1f5fbf"; // the bars and lines; 5.9:1 on white
const GOAL = "#a1260d"; // a quota or reference line
const TRACK = "#e6e9ee"; // the empty part of a bar

export function escape(text) {
  return String(text ?? "").replace(
    /[&<>"']/g,
    (c) => ({ "&": "&amp;", "<": "&lt;", ">": "&gt;", '"': "&quot;", "'": "&#39;" })[c],
  );
}

const round = (x) => Math.round(x * 10) / 10;

function svg(height, body) {
  return (
    `<svg class="chart" viewBox="0 0 ${WIDTH} ${height}" width="${WIDTH}" height="${height}"` +
    ` aria-hidden="true" focusable="false">${body}</svg>`
  );
}

function text(x, y, label, anchor = "start") {
  return `<text x="${round(x)}" y="${round(y)}" text-anchor="${anchor}">${escape(label)}</text>`;
}

/** Horizontal bars: `items` of {label, value, limit} (limit: a quota, or null), one scale. */
export function bars(items, { labelWidth = 150 } = {}) {
  const row = 22;
  const span = WIDTH - labelWidth - 60;
  const most = Math.max(1, ...items.map((item) => Math.max(item.value, item.limit ?? 0)));
  const body = items.map((item, i) => {
    const y = i * row + 4;
    const filled = (item.value / most) * span;
    const limit = item.limit == null ? "" : item.limit;
    const mark =
      item.limit == null
        ? ""
        : `<line x1="${round(labelWidth + (item.limit / most) * span)}" y1="${y - 2}"` +
          ` x2="${round(labelWidth + (item.limit / most) * span)}" y2="${y + 16}"` +
          ` stroke="${GOAL}" stroke-width="2"/>`;
    return (
      text(labelWidth - 6, y + 12, item.label, "end") +
      `<rect x="${labelWidth}" y="${y}" width="${span}" height="14" fill="${TRACK}"/>` +
      `<rect x="${labelWidth}" y="${y}" width="${round(filled)}" height="14" fill="${INK}"/>` +
      mark +
      text(labelWidth + span + 6, y + 12, limit === "" ? item.value : `${item.value}/${limit}`)
    );
  });
  return svg(Math.max(1, items.length) * row + 4, body.join(""));
}

/** Columns of a histogram: `counts` per bin, `labels` under the first, middle and last; a
 * reference line at bin position `mark` (fractional, or null) named `markLabel`. */
export function columns(counts, labels, { mark = null, markLabel = "" } = {}) {
  const height = 140;
  const base = height - 24;
  const most = Math.max(1, ...counts);
  const step = (WIDTH - 20) / Math.max(1, counts.length);
  const body = counts.map((n, i) => {
    const h = (n / most) * (base - 16);
    return `<rect x="${round(10 + i * step + 1)}" y="${round(base - h)}" width="${round(step - 2)}" height="${round(h)}" fill="${INK}"/>`;
  });
  const ticks = [0, Math.floor((counts.length - 1) / 2), counts.length - 1]
    .filter((i, k, all) => all.indexOf(i) === k && labels[i] !== undefined)
    .map((i) => text(10 + (i + 0.5) * step, height - 8, labels[i], "middle"));
  const line =
    mark == null
      ? ""
      : `<line x1="${round(10 + mark * step)}" y1="4" x2="${round(10 + mark * step)}" y2="${base}" stroke="${GOAL}" stroke-width="2" stroke-dasharray="4 3"/>` +
        text(10 + mark * step + 4, 14, markLabel);
  const axis = `<line x1="10" y1="${base}" x2="${WIDTH - 10}" y2="${base}" stroke="#5b6470"/>`;
  return svg(height, body.join("") + axis + ticks.join("") + line);
}

/** A rising step line of `points` [{t, n}] (t in ms since 1970, n the running total) from
 * `from` to `to`, against a goal line at `goal` (or null). */
export function steps(points, { from, to, goal = null, first = "", last = "" }) {
  const height = 140;
  const base = height - 24;
  const top = Math.max(1, goal ?? 0, ...points.map((p) => p.n));
  const x = (t) => 10 + ((t - from) / Math.max(1, to - from)) * (WIDTH - 20);
  const y = (n) => base - (n / top) * (base - 12);
  let path = `M${round(x(from))} ${round(y(0))}`;
  let n = 0;
  for (const point of points) {
    path += ` H${round(x(point.t))} V${round(y(point.n))}`;
    n = point.n;
  }
  path += ` H${round(x(to))}`;
  const target =
    goal == null
      ? ""
      : `<line x1="10" y1="${round(y(goal))}" x2="${WIDTH - 10}" y2="${round(y(goal))}" stroke="${GOAL}" stroke-width="1.5" stroke-dasharray="4 3"/>` +
        text(14, y(goal) - 4, `${goal} wanted`);
  const axis = `<line x1="10" y1="${base}" x2="${WIDTH - 10}" y2="${base}" stroke="#5b6470"/>`;
  return svg(
    height,
    `<path d="${path}" fill="none" stroke="${INK}" stroke-width="2.5"/>` +
      axis +
      target +
      text(10, height - 8, first) +
      text(WIDTH - 10, height - 8, last, "end") +
      text(x(to) - 4, Math.max(12, y(n) - 6), n, "end"),
  );
}
