// localStorage when the browser allows it; otherwise (a third-party iframe with storage blocked,
// private modes) an in-memory store, so the session still runs. Resuming then relies on the
// panel's participant id, which the server recognises.

function probe() {
  try {
    const key = "perceptlab.probe";
    window.localStorage.setItem(key, "1");
    window.localStorage.removeItem(key);
    return window.localStorage;
  } catch {
    const memory = new Map();
    return {
      getItem: (key) => (memory.has(key) ? memory.get(key) : null),
      setItem: (key, value) => memory.set(key, String(value)),
      removeItem: (key) => memory.delete(key),
    };
  }
}

export const storage = probe();
