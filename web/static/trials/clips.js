// Clips are fetched whole before their trial may start, so playback never stalls; the next
// clips are fetched while the participant rates the current one.

export class ClipLoader {
  constructor(onFailure = () => {}, fetch = (...args) => globalThis.fetch(...args)) {
    this.loading = new Map();
    this.onFailure = onFailure;
    this.fetch = fetch;
  }

  load(url) {
    if (!this.loading.has(url)) this.loading.set(url, this.fetchWithRetry(url));
    return this.loading.get(url);
  }

  prefetch(urls) {
    for (const url of urls) this.load(url).catch(() => {});
  }

  release(url) {
    const pending = this.loading.get(url);
    this.loading.delete(url);
    if (pending) pending.then((objectUrl) => URL.revokeObjectURL(objectUrl)).catch(() => {});
  }

  async fetchWithRetry(url, attempts = 6) {
    let wait = 500;
    for (let attempt = 1; ; attempt += 1) {
      try {
        const reply = await this.fetch(url);
        if (!reply.ok) throw new Error(`HTTP ${reply.status}`);
        return URL.createObjectURL(await reply.blob());
      } catch (error) {
        this.onFailure(url, String(error), attempt);
        if (attempt >= attempts) {
          this.loading.delete(url);
          throw error;
        }
        await new Promise((resolve) => setTimeout(resolve, wait));
        wait = Math.min(wait * 2, 8000);
      }
    }
  }
}
