// A picture with its text equivalent: a caption, the SVG (hidden from screen readers), a
// summary sentence anyone can read, and the figures as a table only screen readers get.

import { escape } from "./svg.js";

/** `{name, title, summary, head: [..], body: [[..], ..], svg}` as a <figure>'s markup. */
export function figure({ name, title, summary, head, body, svg }) {
  const cells = (row, tag) => row.map((value) => `<${tag}>${escape(value)}</${tag}>`).join("");
  const rows = body.map((row) => `<tr>${cells(row, "td")}</tr>`).join("");
  return (
    `<figure class="picture" data-picture="${escape(name)}">` +
    `<figcaption>${escape(title)}</figcaption>${svg}` +
    `<p class="summary">${escape(summary)}</p>` +
    `<table class="visually-hidden"><caption>${escape(title)}</caption>` +
    `<thead><tr>${cells(head, "th")}</tr></thead><tbody>${rows}</tbody></table></figure>`
  );
}
