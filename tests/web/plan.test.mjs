// The app's key planning (web/app/plan.js) on the clip's own time: default keys and SILK's
// limits follow the frame rate, and the page's messages give them in the clip's frames and in
// seconds. Pure functions: no core needed.
import assert from 'node:assert/strict';
import { test } from 'node:test';

import { defaultKeys, formatKeys, keyList, planGaps, seconds } from '../../web/app/plan.js';

const keysOf = (flags) => formatKeys(keyList(flags));

test('default keys: 1/3 s of context, then a key every 4/3 s, at any frame rate', () => {
  assert.equal(keysOf(defaultKeys(273)), '0-9,40,80,120,160,200,240');
  assert.equal(keysOf(defaultKeys(273, 10, 30)), '0-9,40,80,120,160,200,240');
  assert.equal(keysOf(defaultKeys(994, 40, 120)), '0-39,160,320,480,640,800,960');
  assert.equal(keysOf(defaultKeys(1500, 80, 240)), '0-79,320,640,960,1280');
  // The same seconds at every rate: the first gap lasts 1 s, the keys end ~21 s in.
  for (const fps of [24, 30, 60, 120, 240]) {
    const context = Math.round((10 * fps) / 30);
    const keys = keyList(defaultKeys(Math.round(60 * fps), context, fps));
    const times = [...keys].filter((f) => f >= context).map((f) => f / fps);
    assert.ok(Math.abs(times[0] - 4 / 3) < 0.05, `${fps} fps: the first key after the context at ${times[0]} s`);
    assert.ok(Math.abs(times.at(-1) - 20) < 1.4, `${fps} fps: the last key at ${times.at(-1)} s`);
    assert.equal(keys[context - 1], context - 1);
  }
  assert.equal(keysOf(defaultKeys(5, 40, 120)), '0-4', 'a clip shorter than the context');
});

test('limits in the clip\'s frames and in seconds: a 120 fps take', () => {
  const at120 = { method: 'silk', context: 40, maxGap: 485, fps: 120 };
  const plan = planGaps(Int32Array.from([3, 200, 800]), 1000, at120);
  const texts = plan.issues.map((i) => `${i.level}: ${i.text}`).join('\n');
  assert.match(texts, /warn: The gap 3→200 \(196 frames, 1\.63 s\) has only 4 frames up to its first key; SILK reads 40 context frames \(0\.33 s\), so frame 0 stands in for the 36 missing\./);
  assert.match(texts, /error: The gap 200→800 \(599 frames, 4\.99 s\) is longer than 485 frames \(4\.04 s\), the most SILK fills: it stays as in the take\./);
  assert.deepEqual(plan.gaps.map((g) => g.usable), [true, false]);
  assert.equal(plan.filled, 196);
  // At 30 fps: a gap of exactly the limit, 120 frames (4 s), is filled; one more frame is not.
  const at30 = { context: 10, maxGap: 120, fps: 30 };
  const limit = planGaps(Int32Array.from([3, 124]), 200, at30);
  assert.match(limit.issues.map((i) => i.text).join('\n'), /The gap 3→124 \(120 frames, 4 s\) has only 4 frames up to its first key; SILK reads 10 context frames \(0\.33 s\)/);
  assert.ok(limit.gaps[0].usable);
  assert.match(planGaps(Int32Array.from([3, 125]), 200, at30).issues.map((i) => i.text).join('\n'),
    /The gap 3→125 \(121 frames, 4\.03 s\) is longer than 120 frames \(4 s\), the most SILK fills/);
  // Interpolation has no limits.
  assert.ok(planGaps(Int32Array.from([200, 800]), 1000, { ...at120, method: 'interp' }).gaps[0].usable);
});

test('seconds as the page writes them', () => {
  assert.deepEqual([4, 1 / 3, 4 / 3, 5.3, 4.0416, 0.125, 12.345].map(seconds), ['4 s', '0.33 s', '1.33 s', '5.3 s', '4.04 s', '0.13 s', '12.3 s']);
});
