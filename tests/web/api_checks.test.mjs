// The package's API under careless or hostile calls: keys given as an array are checked
// exactly as the same keys as text (the core's parse_keys, the same messages); options,
// clips, maxGap and setLocal's arrays of the wrong kind are refused with messages naming
// what was passed; setLocal normalises rotations near unit length and refuses the others; a
// disposed Silk says so, and one disposed during an 'ort' run lets the run finish; toBvh()
// keeps a UTF-8 byte order mark.
// Needs `scripts/build wasm` (web/dist/).
import assert from 'node:assert/strict';
import fs from 'node:fs';
import path from 'node:path';
import { test } from 'node:test';

import { MAX_GAP_LIMIT, createSilk } from '../../web/node.js';
import { ortBackend } from '../../web/ort.js';
import { root } from './support.mjs';

const tinyModel = path.join(root, 'models/fixtures/tiny.safetensors');
const runText = fs.readFileSync(path.join(root, 'samples/bandai/dataset-2_run_normal_001.bvh'), 'utf8');  // 68 frames, 22 joints
const silk = await createSilk({ modelBytes: fs.readFileSync(tinyModel), modelName: 'tiny.safetensors' });
const interp = { method: 'interp' };

/** The message `run` throws (or rejects with). */
async function messageOf(run) {
  try {
    await run();
  } catch (e) {
    return e.message;
  }
  assert.fail(`${run} did not throw`);
}

test('keys as an array are checked as the same text is, with the same message', async () => {
  const clip = silk.parseBvh(runText, 'run.bvh');
  const cases = [
    [[0, 1.5, 40], '0,1.5,40'],
    [[0, 2 ** 32 + 40], '0,4294967336'],
    [[0, NaN, 40], '0,NaN,40'],
    [[0, -1, 40], '0,-1,40'],
    [[0, Infinity], '0,Infinity'],
    [[5], '5'],
    [[], ''],
    [[5, 3], '5,3'],
    [[0, 0, 5], '0,0,5'],
    [[0, 300], '0,300'],
    [Float64Array.from([0, 2.5]), '0,2.5'],
  ];
  for (const [array, text] of cases) {
    const expected = await messageOf(() => silk.inbetweenSync(clip, text, interp));
    assert.equal(await messageOf(() => silk.inbetweenSync(clip, array, interp)), expected, `[${array}]`);
    assert.equal(await messageOf(() => silk.inbetween(clip, array)), expected, `[${array}] with SILK`);
  }
  assert.equal(await messageOf(() => silk.inbetweenSync(clip, [0, 1.5, 40])), "keys '0,1.5,40': expected a frame number, found '1.5'");
  // What is not a number, or not keys at all, is named.
  assert.equal(await messageOf(() => silk.inbetweenSync(clip, [0, 'a', 40], interp)), "keys[1] is the string 'a': expected a frame number");
  assert.equal(await messageOf(() => silk.inbetweenSync(clip, [0, null, 40], interp)), 'keys[1] is null: expected a frame number');
  for (const [keys, what] of [[40, 'the number 40'], [{}, 'an object'], [null, 'null'], [undefined, 'undefined']])
    assert.equal(await messageOf(() => silk.inbetween(clip, keys)), `keys are text such as '0-9,40,80' or an array of frame numbers, not ${what}`);
  // Good keys give the same in-between however they come.
  const text = silk.inbetweenSync(clip, '0-9,30,60');
  for (const keys of [[0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 30, 60], Int32Array.from([0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 30, 60])]) {
    const array = silk.inbetweenSync(clip, keys);
    assert.deepEqual(array.gaps, text.gaps);
    assert.deepEqual(array.clip.localRotations(), text.clip.localRotations());
  }
  assert.equal(await messageOf(() => silk.parseKeys(40, clip.frames)), "parseKeys reads text such as '0-9,40,80', not the number 40");
});

test('options and clips of the wrong kind are refused, naming what was passed', async () => {
  const clip = silk.parseBvh(runText, 'run.bvh');
  assert.equal(await messageOf(() => silk.inbetween(clip, '0,5', 'interp')),
    "inbetween's options are an object such as { method: 'interp' }, not the string 'interp'");
  assert.equal(await messageOf(() => silk.inbetween(clip, '0,5', null)), "inbetween's options are an object such as { method: 'interp' }, not null");
  assert.equal(await messageOf(() => silk.inbetweenSync(clip, '0,5', 'interp')),
    "inbetweenSync's options are an object such as { method: 'interp' }, not the string 'interp'");
  for (const [value, what] of [[{}, 'an object'], [null, 'null'], [runText, `the string '${runText.slice(0, 40)}…'`], [[clip], 'an array of 1 item']]) {
    const expected = `expected a Clip (from silk.parseBvh or silk.inbetween), got ${what}`;
    assert.equal(await messageOf(() => silk.inbetween(value, '0,5')), expected);
    assert.equal(await messageOf(() => silk.inbetweenSync(value, '0,5', interp)), expected);
    assert.equal(await messageOf(() => silk.fitsDirectly(value)), expected);
  }
  assert.equal(await messageOf(() => silk.parseBvh(42)), 'parseBvh reads BVH text (a string), not the number 42');
  await assert.rejects(createSilk('ort'), { message: "createSilk's options are an object such as { maxGap: 60 }, not the string 'ort'" });
  // ONNX Runtime is an import of its own: the name alone is refused with the import to use.
  await assert.rejects(createSilk({ backend: 'ort' }),
    { message: "the 'ort' backend is an import of its own: import { ortBackend } from 'silk-web/ort' and pass { backend: ortBackend }" });
  await assert.rejects(createSilk({ backend: 'onnx' }), { message: "unknown backend the string 'onnx': expected 'wasm' or ortBackend from 'silk-web/ort'" });
});

test('a clip of another wasm module is refused as such', async () => {
  const clip = silk.parseBvh(runText, 'run.bvh');
  const other = await createSilk({ modelBytes: null, wasmBinary: fs.readFileSync(path.join(root, 'web/dist/silk-core.wasm')) });
  assert.equal(await messageOf(() => other.inbetweenSync(clip, '0,5', interp)),
    "the clip 'run.bvh' belongs to another wasm module (a createSilk() with its own wasmBinary or wasmUrl): parse its toBvh() with this Silk object's parseBvh");
  assert.equal(other.inbetweenSync(other.parseBvh(clip.toBvh(), 'run.bvh'), '0,5', interp).gaps.length, 1);
});

test('createSilk bounds maxGap', async () => {
  const clip = silk.parseBvh(runText, 'run.bvh');

  for (const [maxGap, what] of [[1e6, 'the number 1000000'], [0, 'the number 0'], [1.5, 'the number 1.5'], ['120', "the string '120'"], [NaN, 'the number NaN']])
    await assert.rejects(createSilk({ modelBytes: null, maxGap }),
      { message: `maxGap is ${what}: expected a whole number of model frames (30 fps) from 1 to ${MAX_GAP_LIMIT} (30 s)` });
  const longest = await createSilk({ modelBytes: fs.readFileSync(tinyModel), maxGap: MAX_GAP_LIMIT });
  assert.equal(longest.limits.maxGap, 900);
  assert.equal(longest.inbetweenSync(clip, '0-9,67').gaps.length, 1);
  longest.dispose();
});

test('setLocal: rotations near unit length are normalised, others refused naming the joint, frame and length', () => {
  const clip = silk.parseBvh(runText, 'run.bvh');
  const world = clip.globalPositions();
  const J = clip.skeleton.names.length, hand = clip.skeleton.names.indexOf('Hand_R');
  // 0.09 % too long: within the tolerance, so the clip keeps its shape in memory and in its file.
  clip.setLocal(clip.localRotations().map((v) => v * 1.0009));
  const stretched = clip.globalPositions(), reread = silk.parseBvh(clip.toBvh(), 'reread.bvh').globalPositions();
  let worst = 0, file = 0;
  for (let i = 0; i < world.length; ++i) {
    worst = Math.max(worst, Math.abs(stretched[i] - world[i]));
    file = Math.max(file, Math.abs(reread[i] - stretched[i]));
  }
  assert.ok(worst < 1e-9, `the poses changed by ${worst} cm (Hand_R at frame 0: ${stretched.slice(3 * hand, 3 * hand + 3)})`);
  assert.ok(file < 1e-3, `memory and file differ by ${file} cm`);
  for (let i = 0; i < J; ++i) {
    const q = clip.localRotations().subarray(4 * i, 4 * i + 4);
    assert.ok(Math.abs(Math.hypot(...q) - 1) < 1e-12, `joint ${i} is unit`);
  }
  // 1 % too long, at one joint of one frame: refused, and the clip is as it was.
  const before = clip.localRotations(), bad = clip.localRotations();
  for (let k = 0; k < 4; ++k) bad[4 * (3 * J + hand) + k] *= 1.01;
  assert.throws(() => clip.setLocal(bad),
    { message: "run.bvh: frame 3, joint 'Hand_R': the rotation (w, x, y, z) has length 1.010000: expected a unit quaternion, length 1 within 0.001" });
  assert.deepEqual(clip.localRotations(), before);
  // Arguments of the wrong kind or size never reach the core's copy.
  const n = clip.frames * J;
  assert.throws(() => clip.setLocal(undefined), { message: `run.bvh: local rotations: expected ${4 * n} numbers (an array or a typed array), found undefined` });
  assert.throws(() => clip.setLocal({ length: 4 * n }), { message: `run.bvh: local rotations: expected ${4 * n} numbers (an array or a typed array), found an object` });
  assert.throws(() => clip.setLocal(new Array(2 ** 31)), { message: `run.bvh: local rotations: expected ${4 * n} numbers, found 2147483648` });
  assert.throws(() => clip.setLocal(before, 'xyz'), { message: `run.bvh: local positions: expected ${3 * n} numbers (an array or a typed array), found the string 'xyz'` });
});

test('a disposed Silk says so', async () => {
  const own = await createSilk({ modelBytes: fs.readFileSync(tinyModel) });
  const clip = own.parseBvh(runText, 'run.bvh');
  own.dispose();
  assert.ok(own.model, 'silk.model still describes the model');
  const disposed = 'this Silk object has been disposed: createSilk() makes a new one';
  assert.equal(await messageOf(() => own.inbetweenSync(clip, '0-9,30')), disposed);
  assert.equal(await messageOf(() => own.inbetween(clip, '0-9,30', interp)), disposed);
  assert.equal(await messageOf(() => own.parseBvh(runText)), disposed);
});

test('an ort Silk disposed during a run lets the run finish, then refuses', async () => {
  const clip = silk.parseBvh(runText, 'run.bvh');
  const disposed = 'this Silk object has been disposed: createSilk() makes a new one';
  const ort = await createSilk({ backend: ortBackend, modelUrl: tinyModel });
  const running = ort.inbetween(clip, '0-9,30,60');  // two gaps: two network runs
  ort.dispose();
  const result = await running;
  const expected = silk.inbetweenSync(clip, '0-9,30,60');
  assert.deepEqual(result.filled, expected.filled);
  const a = result.clip.globalPositions(), b = expected.clip.globalPositions();
  assert.ok(a.every((v, i) => Math.abs(v - b[i]) <= 1e-4 * Math.max(1, Math.abs(b[i]))), 'the run gives the wasm engine\'s in-between');
  assert.equal(await messageOf(() => ort.inbetween(clip, '0-9,30')), disposed);
});

test('toBvh keeps a UTF-8 byte order mark', () => {
  const clip = silk.parseBvh(`\uFEFF${runText}`, 'bom.bvh');
  assert.equal(clip.frames, 68);
  assert.equal(clip.toBvh(), `\uFEFF${runText}`);
  const filled = silk.inbetweenSync(clip, '0-9,30').clip.toBvh();
  assert.ok(filled.startsWith('\uFEFFHIERARCHY'));
  assert.equal(filled.length, silk.inbetweenSync(silk.parseBvh(runText), '0-9,30').clip.toBvh().length + 1);
  assert.ok(clip.toBvh({ fresh: true }).startsWith('HIERARCHY'), 'printed anew, it is the writer\'s text');
});
