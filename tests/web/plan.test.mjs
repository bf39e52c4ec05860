// The core's plan of an in-between through the package (silk.plan, skipLongGaps, silk.fit, the
// core's defaults) and the page's words for it (web/app/plan.js): default keys and SILK's
// limits follow the frame rate, and the messages give them in the clip's frames and seconds.
// Needs `scripts/build wasm` (web/dist/).
import assert from 'node:assert/strict';
import fs from 'node:fs';
import path from 'node:path';
import { before, test } from 'node:test';

import { defaultKeys, formatKeys, keyList, planMessages, seconds } from '../../web/app/plan.js';
import { createSilk } from '../../web/node.js';
import { ortBackend } from '../../web/ort.js';
import { root } from './support.mjs';

const keysOf = (flags) => formatKeys(keyList(flags));
const tinyModel = path.join(root, 'models/fixtures/tiny');
const walk = fs.readFileSync(path.join(root, 'samples/bandai/dataset-2_walk_normal_001.bvh'), 'utf8');
let silk, ort;

before(async () => {
  silk = await createSilk({ modelUrl: `${tinyModel}.safetensors` });
  ort = await createSilk({ modelUrl: `${tinyModel}.safetensors`, backend: ortBackend });
});

/** A clip of two joints, `frames` frames at `fps`: SILK's plan needs only its frames and time. */
function stick(frames, fps) {
  const line = '0 90 0 0 0 0 0 0 0\n';
  return silk.parseBvh('HIERARCHY\nROOT Pelvis\n{\n\tOFFSET 0 0 0\n\tCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n' +
    '\tJOINT Neck\n\t{\n\t\tOFFSET 0 50 0\n\t\tCHANNELS 3 Zrotation Xrotation Yrotation\n\t\tEnd Site\n\t\t{\n\t\t\tOFFSET 0 20 0\n\t\t}\n\t}\n}\n' +
    `MOTION\nFrames: ${frames}\nFrame Time: ${(1 / fps).toFixed(6)}\n${line.repeat(frames)}`, `stick-${fps}.bvh`);
}

const words = (clip, keys, method = 'silk') =>
  planMessages(Int32Array.from(keys), silk.plan(clip, keys, { method }), { method, fps: 1 / clip.frameTime });

test('default keys: 1/3 s of context, then a key every 4/3 s, at any frame rate', () => {
  assert.equal(keysOf(defaultKeys(273, 10, 30)), '0-9,40,80,120,160,200,240');
  assert.equal(keysOf(defaultKeys(994, 40, 120)), '0-39,160,320,480,640,800,960');
  assert.equal(keysOf(defaultKeys(1500, 80, 240)), '0-79,320,640,960,1280');
  // The same seconds at every rate: the first gap lasts 1 s, the keys end ~21 s in.
  for (const fps of [24, 30, 60, 120, 240]) {
    const context = silk.limitsFor(1 / fps).context;
    const keys = keyList(defaultKeys(Math.round(60 * fps), context, fps));
    const times = [...keys].filter((f) => f >= context).map((f) => f / fps);
    assert.ok(Math.abs(times[0] - 4 / 3) < 0.05, `${fps} fps: the first key after the context at ${times[0]} s`);
    assert.ok(Math.abs(times.at(-1) - 20) < 1.4, `${fps} fps: the last key at ${times.at(-1)} s`);
    assert.equal(keys[context - 1], context - 1);
  }
  assert.equal(keysOf(defaultKeys(5, 40, 120)), '0-4', 'a clip shorter than the context');
});

test("the core's limits and defaults: the package restates none of them", async () => {
  assert.deepEqual({ ...silk.limits }, { fps: 30, context: 10, contextSeconds: 1 / 3, maxGap: 120, maxGapSeconds: 4 });
  const at120 = silk.limitsFor(0.008333);
  assert.deepEqual([at120.context, at120.maxGap], [40, 485]);
  const short = await createSilk({ modelBytes: null, maxGap: 45 });
  assert.equal(short.limitsFor(0.008333).maxGap, 185);
  assert.throws(() => silk.limitsFor(0), { message: 'expected a frame time from 1e-05 to 3600 s, found 0' });
  assert.throws(() => silk.limitsFor(1e300), { message: 'expected a frame time from 1e-05 to 3600 s, found 1e+300' });
});

test('limits in the clip\'s frames and in seconds: a 120 fps take', () => {
  const at120 = stick(1000, 120);
  const plan = words(at120, [3, 200, 800]);
  const texts = plan.issues.map((i) => `${i.level}: ${i.text}`).join('\n');
  assert.match(texts, /warn: The gap 3→200 \(196 frames, 1\.63 s\) has only 4 frames up to its first key; SILK reads 40 context frames \(0\.33 s\), so frame 0 stands in for the 36 missing\./);
  assert.match(texts, /error: The gap 200→800 \(599 frames, 4\.99 s\) is longer than 485 frames \(4\.04 s\), the most SILK fills: it stays as in the take\./);
  assert.deepEqual(plan.gaps.map((g) => g.usable), [true, false]);
  assert.equal(plan.filled, 196);
  // At 30 fps: a gap of exactly the limit, 120 frames (4 s), is filled; one more frame is not.
  const at30 = stick(200, 30);
  const limit = words(at30, [3, 124]);
  assert.match(limit.issues.map((i) => i.text).join('\n'), /The gap 3→124 \(120 frames, 4 s\) has only 4 frames up to its first key; SILK reads 10 context frames \(0\.33 s\)/);
  assert.ok(limit.gaps[0].usable);
  assert.match(words(at30, [3, 125]).issues.map((i) => i.text).join('\n'),
    /The gap 3→125 \(121 frames, 4\.03 s\) is longer than 120 frames \(4 s\), the most SILK fills/);
  // Interpolation has no limits; a gap after one left as it is reads the take there.
  assert.ok(words(at120, [200, 800], 'interp').gaps[0].usable);
  const after = words(at30, [0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 150, 160]);
  assert.match(after.issues.map((i) => i.text).join('\n'), /The gap 150→160 \(9 frames, 0\.3 s\): 9 of its 10 context frames \(141–149\) are not keys/);
  assert.equal(after.gaps[1].warning, '9 context frames are not keys');
  for (const c of [at120, at30]) c.dispose();
});

test('silk.plan reads keys as inbetween does: unordered keys are refused by the core', () => {
  const clip = silk.parseBvh(walk, 'walk.bvh');
  assert.throws(() => silk.plan(clip, '40,0-9'), { message: "keys '40,0-9': '0-9' does not come after frame 40 (keys must increase)" });
  assert.throws(() => silk.plan(clip, [40, 9]), { message: "keys '40,9': '9' does not come after frame 40 (keys must increase)" });
  assert.throws(() => silk.plan(clip, '0,5', { method: 'spline' }), { message: "unknown method 'spline': expected silk, interp or zero" });
  const plan = silk.plan(clip, '0-9,40,200');
  assert.deepEqual(plan.gaps.map(({ startKey, target, length, modelFrames, usable, reason, contextBeforeClip }) =>
    ({ startKey, target, length, modelFrames, usable, reason, contextBeforeClip })), [
    { startKey: 9, target: 40, length: 30, modelFrames: 30, usable: true, reason: '', contextBeforeClip: 0 },
    { startKey: 40, target: 200, length: 159, modelFrames: 159, usable: false, reason: '159 frames (5.3 s) is longer than 120 frames (4 s), the most SILK fills', contextBeforeClip: 0 },
  ]);
  assert.deepEqual([plan.filled, plan.unusable, plan.limits.maxGap, plan.limits.context], [30, 1, 120, 10]);
  clip.dispose();
});

test('skipLongGaps leaves the gaps the plan calls unusable as they are, on both backends', async () => {
  const clip = silk.parseBvh(walk, 'walk.bvh');
  const keys = '0-9,40,200,230';
  assert.throws(() => silk.inbetweenSync(clip, keys, { ik: 'off' }), /between keys 40 and 200 is 159 frames; SILK fills at most 120/);
  assert.throws(() => silk.inbetweenSync(clip, keys, { skipLongGaps: 'yes' }), { message: "options.skipLongGaps is true or false, not the string 'yes'" });
  const alone = [silk.inbetweenSync(clip, '0-9,40', { ik: 'off' }), silk.inbetweenSync(clip, '200,230', { ik: 'off' })];
  const J = clip.skeleton.names.length, take = clip.localRotations();
  for (const s of [silk, ort]) {
    const r = await s.inbetween(clip, keys, { ik: 'off', skipLongGaps: true });
    assert.deepEqual(r.gaps, [{ startKey: 9, target: 40, length: 30 }, { startKey: 200, target: 230, length: 29 }]);
    assert.deepEqual(r.skipped, [{ startKey: 40, target: 200, length: 159 }]);
    const q = r.clip.localRotations();
    assert.deepEqual(q.subarray(41 * J * 4, 200 * J * 4), take.subarray(41 * J * 4, 200 * J * 4), `${s.backend}: the skipped gap is the take's`);
    assert.equal(r.filled.slice(41, 200).some(Boolean), false);
    // Each filled gap is what a run of its own keys gives.
    const near = (a, b) => a.every((v, i) => Math.abs(v - b[i]) <= 1e-4);
    assert.ok(near(q.subarray(10 * J * 4, 40 * J * 4), alone[0].clip.localRotations().subarray(10 * J * 4, 40 * J * 4)), s.backend);
    assert.ok(near(q.subarray(201 * J * 4, 230 * J * 4), alone[1].clip.localRotations().subarray(201 * J * 4, 230 * J * 4)), s.backend);
    r.clip.dispose();
  }
  assert.deepEqual((await silk.inbetween(clip, '0-9,40', { method: 'interp' })).skipped, []);
  for (const r of alone) r.clip.dispose();
  clip.dispose();
});

test('silk.fit: whether SILK runs on a clip and how, as a run decides it', async () => {
  const clip = silk.parseBvh(walk, 'walk.bvh');
  assert.deepEqual({ ...silk.fit(clip) }, { runs: true, direct: true, reason: '' });
  const figure = stick(60, 30);
  const fit = silk.fit(figure);
  assert.equal(fit.runs, false);
  assert.match(fit.reason, /^SILK cannot run on this clip's skeleton: .+ \(interpolation and zero velocity still work\)$/);
  assert.throws(() => silk.inbetweenSync(figure, '0,30'), { message: fit.reason });
  const none = await createSilk({ modelBytes: null });
  assert.deepEqual({ ...none.fit(clip) }, { runs: false, direct: false, reason: 'no model is loaded: interpolation and zero velocity only' });
  for (const c of [clip, figure]) c.dispose();
});

test('seconds as the page writes them', () => {
  assert.deepEqual([4, 1 / 3, 4 / 3, 5.3, 4.0416, 0.125, 12.345].map(seconds), ['4 s', '0.33 s', '1.33 s', '5.3 s', '4.04 s', '0.13 s', '12.3 s']);
});
