// The participant-facing texts in the study's language: the server's catalog for it
// (web/messages/LANG.json), embedded in the page's config. `t("key", {name: value})` fills
// placeholders. main.js hands the catalog over (`useMessages`); a module imported on its own in a
// page reads the page's embedded config on first use.

let table = null;

export function useMessages(messages) {
  table = messages || {};
}

function embedded() {
  const config = globalThis.document?.getElementById("config")?.textContent;
  return JSON.parse(config || "{}").messages || {};
}

export function t(key, values = {}) {
  table ??= embedded();
  const text = table[key];
  if (text === undefined) throw new Error(`no text '${key}' in the message catalog`);
  return text.replace(/\{(\w+)\}/g, (whole, name) =>
    name in values ? String(values[name]) : whole,
  );
}
