// A clip in-betweened by `silk inbetween` opens in three.js's BVHLoader, with the input's
// skeleton and frames, and its untouched frames equal to the input's.
import assert from 'node:assert/strict';
import fs from 'node:fs';
import path from 'node:path';
import { test } from 'node:test';
import { BVHLoader } from 'three/examples/jsm/loaders/BVHLoader.js';

import { root, shippedModel, silk, tempDir } from './support.mjs';

function load(file) {
  return new BVHLoader().parse(fs.readFileSync(file, 'utf8'));
}

test('an in-betweened Bandai Namco test clip opens in three.js BVHLoader', () => {
  const input = path.join(root, 'samples/bandai/dataset-2_walk_normal_001.bvh');
  const output = path.join(tempDir(), 'inbetween.bvh');
  const report = silk('inbetween', input, '--keys', '0-9,40,70', '--model', `${shippedModel}.safetensors`, '-o', output);
  assert.match(report, /gap 10-39: 30 frames/);

  const before = load(input), after = load(output);
  assert.equal(after.skeleton.bones.length, before.skeleton.bones.length);
  assert.equal(after.skeleton.bones.filter((b) => b.name !== 'ENDSITE').length, 22);  // End Sites are bones too
  assert.equal(after.clip.tracks.length, before.clip.tracks.length);
  assert.ok(Math.abs(after.clip.duration - before.clip.duration) < 1e-9);

  const hipsPosition = (result) => result.clip.tracks.find((t) => t.name === 'Hips.position').values;
  const a = hipsPosition(before), b = hipsPosition(after);
  assert.equal(a.length, b.length);
  let changed = 0;
  for (let f = 0; f < a.length / 3; ++f) {
    const same = [0, 1, 2].every((k) => a[3 * f + k] === b[3 * f + k]);
    const inGap = (f > 9 && f < 40) || (f > 40 && f < 70);
    if (!inGap) assert.ok(same, `frame ${f} outside the gaps is the input's`);
    changed += !same;
    for (let k = 0; k < 3; ++k) assert.ok(Number.isFinite(b[3 * f + k]));
  }
  assert.ok(changed > 30, `the gaps were filled (${changed} frames changed)`);
});
