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

  // Every joint's tracks (positions and rotations), not only the hips': the frames outside
  // the gaps are the input's exactly, every value is finite, and the gaps moved the body.
  const inGap = (f) => (f > 9 && f < 40) || (f > 40 && f < 70);
  const frames = before.clip.tracks[0].times.length;
  let hipsChanged = 0, rotationTracks = 0;
  for (const [t, track] of before.clip.tracks.entries()) {
    const other = after.clip.tracks[t];
    assert.equal(other.name, track.name);
    const size = track.getValueSize(), a = track.values, b = other.values;
    assert.equal(b.length, a.length, track.name);
    assert.equal(a.length, frames * size, track.name);
    let changed = 0, moves = false;
    for (let f = 0; f < frames; ++f) {
      let same = true;
      for (let k = 0; k < size; ++k) {
        assert.ok(Number.isFinite(b[size * f + k]), `${track.name} at frame ${f} is finite`);
        same &&= a[size * f + k] === b[size * f + k];
        moves ||= inGap(f) && a[size * f + k] !== a[size * 10 + k];
      }
      if (!inGap(f)) assert.ok(same, `${track.name} at frame ${f}, outside the gaps, is the input's`);
      changed += !same;
    }
    if (track.name === 'Hips.position') hipsChanged = changed;
    // A joint the take moves in the gaps is in-betweened there, not copied from the take.
    if (moves) assert.ok(changed > 0, `${track.name} moves in the take's gaps, and the in-between differs from it`);
    rotationTracks += track.name.endsWith('.quaternion') && moves;
  }
  assert.ok(hipsChanged > 30, `the gaps moved the hips (${hipsChanged} frames changed)`);
  assert.ok(rotationTracks > 0, 'the take turns joints in the gaps');
});
