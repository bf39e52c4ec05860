// Paths and helpers shared by the Node tests: the native CLI they drive and the files they read.
import assert from 'node:assert/strict';
import { execFileSync } from 'node:child_process';
import fs from 'node:fs';
import os from 'node:os';
import path from 'node:path';
import { after, before } from 'node:test';
import { fileURLToPath } from 'node:url';

import { createSilk } from '../../web/node.js';
import { ortBackend } from '../../web/ort.js';

export const root = path.resolve(path.dirname(fileURLToPath(import.meta.url)), '../..');
export const silkCli = process.env.SILK_CLI ?? path.join(root, 'build/release/silk');
export const shippedModel = path.join(root, 'models/silk-small-bandai');
/** The shared motion capture beside the project (read-only): CMU, LaFAN1 excerpts, Bandai Namco. */
export const sharedData = process.env.SILK_SHARED_DATA ?? path.resolve(root, '../shared/data');

/** Runs the silk CLI; returns stdout, throws with stderr on a non-zero exit. */
export function silk(...args) {
  return execFileSync(silkCli, args, { encoding: 'utf8', maxBuffer: 256 << 20, stdio: ['ignore', 'pipe', 'pipe'] });
}

export function tempDir() {
  return fs.mkdtempSync(path.join(os.tmpdir(), 'silk-web-test-'));
}

/** A deterministic stream of normal numbers (Box-Muller on a 32-bit LCG). */
export function normals(seed) {
  let s = seed >>> 0;
  const uniform = () => ((s = (Math.imul(s, 1664525) + 1013904223) >>> 0) + 0.5) / 4294967296;
  return () => Math.sqrt(-2 * Math.log(uniform())) * Math.cos(2 * Math.PI * uniform());
}

/**
 * Both backends (the wasm engine and ONNX Runtime), made before a test file's tests and
 * disposed after them; `files` are the data the file needs, checked first. `take` receives
 * them ({ wasm, ort }) once made.
 */
export function bothBackends(files, take) {
  const backends = { wasm: null, ort: null };
  before(async () => {
    for (const f of files) assert.ok(fs.existsSync(f), `${f} is missing (SILK_SHARED_DATA)`);
    backends.wasm = await createSilk();
    backends.ort = await createSilk({ backend: ortBackend });
    take(backends);
  });
  after(() => {
    backends.wasm?.dispose();
    backends.ort?.dispose();
  });
}
