// Who the participant is, as this browser knows it: the panel's URL parameters, the browser's own
// id and the secret that lets only this browser resume its session through a new start.

// 128 random bits as hex. (crypto.randomUUID exists only in secure contexts, and a study may be
// served over plain http or framed by an insecure page.)
export function randomId(crypto = globalThis.crypto) {
  const bytes = crypto.getRandomValues(new Uint8Array(16));
  return Array.from(bytes, (byte) => byte.toString(16).padStart(2, "0")).join("");
}

// A random value kept in `storage` (made on first use).
export function kept(storage, name) {
  let value = storage.getItem(name);
  if (!value) {
    value = randomId();
    storage.setItem(name, value);
  }
  return value;
}

// The browser's own id; the server derives a panel participant's id from the panel's parameter.
export const browserId = (storage) => kept(storage, "perceptlab.client");

// Only the browser holding this secret can resume its session through a new start.
export const resumeSecret = (storage) => kept(storage, "perceptlab.resume");

// The panel's parameters in the page's URL (e.g. PROLIFIC_PID, STUDY_ID, SESSION_ID): they go
// with the session start.
export function panelParams(names, urlParams) {
  return Object.fromEntries(
    names.filter((name) => urlParams.has(name)).map((name) => [name, urlParams.get(name)]),
  );
}

// The panel's participant id when there is one, else the browser's id.
export function clientId(config, panel, storage) {
  if (config.id_param && panel[config.id_param]) return panel[config.id_param];
  return browserId(storage);
}
