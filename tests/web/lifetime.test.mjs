// Clips left to the garbage collector are freed: a loop that parses a clip and in-betweens it
// 5,000 times, disposing of nothing, keeps the wasm heap bounded. The collector runs every 50
// cycles here (as it would in a program that allocates JavaScript objects too); what this
// checks is that the clips it finds are then freed although the loop never waits on anything
// but inbetween(), and that no result holds its input.
// Needs `scripts/build wasm` (web/dist/).
import assert from 'node:assert/strict';
import fs from 'node:fs';
import path from 'node:path';
import { test } from 'node:test';
import v8 from 'node:v8';
import vm from 'node:vm';

import { loadCore } from '../../web/core.js';
import { createSilk } from '../../web/node.js';
import { root } from './support.mjs';

v8.setFlagsFromString('--expose-gc');
const gc = vm.runInNewContext('gc');

const CYCLES = 5000;
/** The wasm heap may grow by this much over the loop: each cycle's clips hold about 0.3 MB. */
const HEAP_BOUND = 32 * 1024 * 1024;

test(`${CYCLES} parse + in-between cycles without dispose() keep the wasm heap within ${HEAP_BOUND >> 20} MiB`, { timeout: 180_000 }, async () => {
  const silk = await createSilk({ modelBytes: fs.readFileSync(path.join(root, 'models/fixtures/tiny.safetensors')) });
  const core = await loadCore();  // the module createSilk shares
  const text = fs.readFileSync(path.join(root, 'samples/bandai/dataset-2_run_normal_001.bvh'), 'utf8');  // 68 frames
  const heap = () => core.HEAP8.buffer.byteLength;
  let c = silk.parseBvh(text);
  await silk.inbetween(c, '0-9,30,60');  // the engine is built: its network is no clip's
  const start = heap();
  for (let i = 1; i <= CYCLES; ++i) {
    c = silk.parseBvh(text);
    await silk.inbetween(c, '0-9,30,60');
    if (i % 50 === 0) gc();
  }
  const grown = heap() - start;
  assert.ok(grown <= HEAP_BOUND, `the wasm heap grew by ${(grown / 2 ** 20).toFixed(0)} MiB over ${CYCLES} cycles (from ${(start / 2 ** 20).toFixed(0)} MiB)`);
});
