// Loading the wasm core (web/dist/silk-core.mjs + .wasm, built by `scripts/build wasm`) and
// the two conventions of its bindings (wasm/bindings.cpp): a call that fails returns null and
// leaves its message in lastError(), and every object it returns is a handle on wasm memory
// that must be deleted.

import createSilkCore from './dist/silk-core.mjs';

// What only Node has, given by the package's Node entry (node.js) so that nothing here names
// a Node module a bundler would then try to put in a browser bundle.
let files = null;  // { base: the working folder as a file: URL, read(url) -> bytes }

/** Called once by node.js: file: URLs are then read from disk, relative ones from `base`. */
export function useFiles(host) {
  files = host;
}

/** A URL from a URL or a string, relative to the page (browser) or the working folder (Node). */
export function resolveUrl(url) {
  return new URL(url, files ? files.base : globalThis.location?.href);
}

/**
 * Bytes of a URL: read from disk for file: URLs (Node), fetched otherwise. Node's own fetch
 * refuses file: URLs, and Emscripten 3.1.6's loader would use it, so Node always comes here.
 */
export async function loadBytes(url) {
  url = resolveUrl(url);
  if (url.protocol === 'file:') {
    if (!files) throw new Error(`${url}: file: URLs are read by the package's Node entry (import 'silk-web' under Node)`);
    return files.read(url);
  }
  const response = await fetch(url);
  if (!response.ok) throw new Error(`${url}: ${response.status} ${response.statusText}`);
  return new Uint8Array(await response.arrayBuffer());
}

let shared = null;  // the core every createSilk() without its own .wasm shares

/**
 * The wasm module. `wasmBinary` (bytes) or `wasmUrl` override where the .wasm comes from and
 * give a module of their own; otherwise one module is shared, so that a clip parsed by one
 * Silk object can be in-betweened by another (a handle only means something in its module).
 */
export function loadCore({ wasmBinary, wasmUrl } = {}) {
  if (wasmBinary || wasmUrl) return instantiate(wasmBinary, wasmUrl);
  shared ??= instantiate().catch((e) => {
    shared = null;  // let a later call try again
    throw e;
  });
  return shared;
}

async function instantiate(wasmBinary, wasmUrl) {
  // Written out in full so that bundlers see the asset and ship it.
  const url = wasmUrl ? resolveUrl(wasmUrl) : new URL('./dist/silk-core.wasm', import.meta.url);
  if (!wasmBinary && (files || url.protocol === 'file:')) wasmBinary = await loadBytes(url);
  return createSilkCore(wasmBinary ? { wasmBinary } : { locateFile: () => url.href });
}

/** The value of a core call, or the core's message as a thrown Error. */
export function check(core, value) {
  if (value === null) throw new Error(core.lastError());
  return value;
}

/** What a value is, for messages that name what the caller passed: "the string 'interp'", "an array of 3 items". */
export function describe(value) {
  if (value === null || value === undefined) return String(value);
  switch (typeof value) {
    case 'string': return `the string '${value.length > 40 ? `${value.slice(0, 40)}…` : value}'`;
    case 'number': case 'bigint': case 'boolean': return `the ${typeof value} ${String(value)}`;
    case 'function': return 'a function';
    case 'symbol': return 'a symbol';
  }
  if (Array.isArray(value)) return `an array of ${value.length} item${value.length === 1 ? '' : 's'}`;
  if (ArrayBuffer.isView(value)) return `a ${value.constructor.name} of ${value.length ?? value.byteLength}`;
  const name = Object.getPrototypeOf(value)?.constructor?.name;
  return name && name !== 'Object' ? `an object of class ${name}` : 'an object';
}

/**
 * Resolves after the event loop's next turn. A FinalizationRegistry's callbacks run only
 * between tasks, so a loop of promises that resolve at once (`await silk.inbetween()` on the
 * wasm backend) would never let the clips it drops be freed.
 */
export function nextTask() {
  if (typeof setImmediate === 'function') return new Promise((resolve) => setImmediate(resolve));  // Node
  return new Promise((resolve) => {
    const { port1, port2 } = new MessageChannel();  // a task at once, where setTimeout may wait 4 ms
    port1.onmessage = () => {
      port1.close();
      resolve();
    };
    port2.postMessage(null);
  });
}

// A wasm handle whose JavaScript owner is collected without dispose() is deleted here. The
// collector does not see wasm memory, so it may wait long before it collects: dispose() is
// the reliable way (web/README.md, "Lifetimes").
const registry = new FinalizationRegistry((handle) => {
  if (!handle.isDeleted()) handle.delete();
});

/** Ties `handle`'s lifetime to `owner`'s; release(owner, handle) deletes it at once. */
export function own(owner, handle) {
  registry.register(owner, handle, owner);
  return handle;
}

export function release(owner, handle) {
  registry.unregister(owner);
  if (handle && !handle.isDeleted()) handle.delete();
}
