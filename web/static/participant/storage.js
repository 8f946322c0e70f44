// localStorage when the browser allows it; otherwise (a third-party iframe with storage blocked,
// private modes) an in-memory store, so the session still runs, but a reload cannot resume it:
// only the browser that kept the session's resume secret can.

export function openStorage(window) {
  try {
    const key = "perceptlab.probe";
    window.localStorage.setItem(key, "1");
    window.localStorage.removeItem(key);
    return window.localStorage;
  } catch {
    return memoryStorage();
  }
}

// A store with localStorage's getItem / setItem / removeItem that keeps nothing past the page.
export function memoryStorage() {
  const memory = new Map();
  return {
    getItem: (key) => (memory.has(key) ? memory.get(key) : null),
    setItem: (key, value) => memory.set(key, String(value)),
    removeItem: (key) => memory.delete(key),
  };
}

// One study's part of the store: its keys are `perceptlab.{slug}.{name}`.
export function studyStore(storage, slug) {
  const key = (name) => `perceptlab.${slug}.${name}`;
  return {
    key,
    get: (name) => storage.getItem(key(name)),
    set: (name, value) => storage.setItem(key(name), value),
    remove: (name) => storage.removeItem(key(name)),
  };
}
