// The page's side of the Worker (worker.js): requests as promises, progress lines, and a
// restart when the Worker dies (the page then reloads what it showed).

export class CoreWorker {
  #worker = null;
  #next = 1;
  #pending = new Map();

  /** onProgress(text) for the Worker's progress lines; onCrash(message) when it dies. */
  constructor({ onProgress = () => {}, onCrash = () => {} } = {}) {
    this.onProgress = onProgress;
    this.onCrash = onCrash;
    this.#start();
  }

  #start() {
    const worker = new Worker(new URL('./worker.js', import.meta.url), { type: 'module', name: 'silk-core' });
    worker.onmessage = ({ data }) => {
      if (data.type === 'progress') return this.onProgress(data.text);
      const waiting = this.#pending.get(data.id);
      if (!waiting) return;
      this.#pending.delete(data.id);
      if (data.ok) waiting.resolve(data.result);
      else waiting.reject(new Error(data.error));
    };
    const died = (e) => {
      e.preventDefault?.();
      const message = `the worker stopped (${e.message || 'it could not load or ran out of memory'})`;
      for (const { reject } of this.#pending.values()) reject(new Error(message));
      this.#pending.clear();
      worker.terminate();
      if (this.#worker === worker) {
        this.#worker = null;
        this.onCrash(message);
      }
    };
    worker.onerror = died;
    worker.onmessageerror = died;
    this.#worker = worker;
  }

  /** A fresh Worker (after a crash): init must be requested again. */
  restart() {
    this.#worker?.terminate();
    this.#start();
  }

  request(type, args = {}, transfer = []) {
    if (!this.#worker) this.#start();
    const id = this.#next++;
    return new Promise((resolve, reject) => {
      this.#pending.set(id, { resolve, reject });
      this.#worker.postMessage({ id, type, ...args }, transfer);
    });
  }
}
