// One way of writing a time on the whole dashboard: ISO 8601 in UTC to the second
// (2026-12-24 01:30:05), as the server stores it and the versions line prints it, whatever the
// browser's locale; "ago" for last seen.

export function when(iso) {
  return iso ? `${iso.slice(0, 10)} ${iso.slice(11, 19)}` : "";
}

export function ago(iso, now = Date.now()) {
  if (!iso) return "never";
  const seconds = Math.max(0, Math.round((now - Date.parse(iso)) / 1000));
  if (seconds < 90) return `${seconds} s ago`;
  if (seconds < 5400) return `${Math.round(seconds / 60)} min ago`;
  return `${Math.round(seconds / 3600)} h ago`;
}

export const cellName = (between) =>
  Object.entries(between)
    .map(([k, v]) => `${k}=${v}`)
    .join(", ") || "all";
