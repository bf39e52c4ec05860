// SILK on any humanoid rig and frame rate through the npm package, on both backends (the wasm
// engine and ONNX Runtime Web): a CMU take at 120 fps and a LaFAN1 excerpt at 30 fps, with the
// shipped model. clip.mapping names the joints that play each body part; in-betweens fill only
// the gaps (every other line of the BVH is the input's, byte for byte), stay finite, equal the
// native CLI's and say how the clip reached the model; limits are given in seconds and in the
// clip's frames; a user mapping with a wrong joint is an Error naming the field; a skeleton
// that is not a humanoid gets the reason and still gets interpolation.
// Needs `scripts/build wasm` (web/dist/), the native CLI (SILK_CLI) and the shared data
// (SILK_SHARED_DATA, default ../shared/data beside the project).
import assert from 'node:assert/strict';
import fs from 'node:fs';
import path from 'node:path';
import { test } from 'node:test';

import { bothBackends, sharedData, silk as cli, tempDir } from './support.mjs';

const cmuFile = path.join(sharedData, 'cmu/131_01.bvh');
const lafanFile = path.join(sharedData, 'lafan1-excerpts/walk1_subject1__frames0-1799.bvh');
const RETARGETED = /^retargeted onto the model's skeleton \(scale \d+(\.\d+)?\)/;

let wasm, ort;
bothBackends([cmuFile, lafanFile], (made) => ({ wasm, ort } = made));

const backends = () => [['wasm', wasm], ['ort', ort]];

/** The motion lines of BVH text (after "Frame Time:"). */
function motionLines(text) {
  const lines = text.split('\n');
  const start = lines.findIndex((l) => l.startsWith('Frame Time:')) + 1;
  return lines.slice(start).filter((l) => l.trim() !== '');
}

function maxRelativeDifference(a, b) {
  assert.equal(a.length, b.length);
  let worst = 0;
  for (let i = 0; i < a.length; ++i) worst = Math.max(worst, Math.abs(a[i] - b[i]) / Math.max(1, Math.abs(b[i])));
  return worst;
}

/**
 * The result of `keys` on `clip`: the gaps are filled (every gap frame's line changed), every
 * other line and the header are the input's bytes, and every pose is finite.
 */
function checkFilled(clip, text, result, keys) {
  const keySet = new Set(keys);
  const out = result.clip.toBvh();
  assert.equal(out.slice(0, out.indexOf('Frame Time:')), text.slice(0, text.indexOf('Frame Time:')), 'the header is the input\'s');
  const input = motionLines(text), lines = motionLines(out);
  assert.equal(lines.length, clip.frames);
  for (let f = 0; f < clip.frames; ++f) {
    const inGap = f > keys[0] && f < keys.at(-1) && !keySet.has(f);
    assert.equal(result.filled[f], inGap ? 1 : 0, `filled[${f}]`);
    if (inGap) assert.notEqual(lines[f], input[f], `gap frame ${f} was in-betweened`);
    else assert.equal(lines[f], input[f], `frame ${f} is the input's line`);
  }
  const { rotations, positions } = result.clip.globalPoses();
  assert.ok(rotations.every(Number.isFinite) && positions.every(Number.isFinite), 'every pose is finite');
  assert.ok(result.clip.localRotations().every(Number.isFinite), 'every local rotation is finite');
}

const range = (a, b) => Array.from({ length: b - a + 1 }, (_, i) => a + i);

test('a CMU take at 120 fps: its mapping, its limits in its frames, SILK on both backends as the CLI', async () => {
  const text = fs.readFileSync(cmuFile, 'utf8');
  const clip = wasm.parseBvh(text, '131_01.bvh');
  assert.equal(clip.mappingError, '');
  const { mapping } = clip;
  assert.ok(Object.isFrozen(mapping) && Object.isFrozen(mapping.parts));
  assert.deepEqual(
    ['hips', 'head', 'left thigh', 'left shin', 'left foot', 'right thigh', 'left upper arm', 'left hand'].map((p) => mapping.joints[p]),
    ['Hips', 'Head', 'LeftHip', 'LeftKnee', 'LeftAnkle', 'RightHip', 'LeftShoulder', 'LeftWrist']);
  assert.equal(mapping.up, '+Y');
  assert.deepEqual(mapping.upVector, [0, 1, 0]);
  assert.equal(mapping.givenBy, '');
  const thigh = mapping.parts.find((p) => p.part === 'left thigh');
  assert.equal(thigh.index, clip.skeleton.names.indexOf('LeftHip'));
  assert.match(thigh.reason, /longest bones/);
  for (const p of mapping.parts) assert.ok(p.reason.length > 10 && clip.skeleton.names[p.index] === p.joint, p.part);
  assert.equal(JSON.parse(mapping.json).left.thigh, 'LeftHip');
  assert.equal(wasm.fitsDirectly(clip), false);

  // Limits: the model's 10 frames of context and 120-frame gap, in seconds and in 120 fps frames.
  assert.deepEqual({ ...wasm.limits }, { fps: 30, context: 10, contextSeconds: 1 / 3, maxGap: 120, maxGapSeconds: 4 });
  const limits = wasm.limitsFor(clip);
  assert.ok(Math.abs(limits.fps - 120) < 0.01);
  assert.equal(limits.context, 40);
  assert.ok(Math.abs(limits.contextSeconds - 1 / 3) < 1e-3 && Math.abs(limits.maxGapSeconds - 4) < 0.05);
  // The longest gap limitsFor gives is the longest the core accepts.
  assert.equal(wasm.inbetweenSync(clip, [0, limits.maxGap + 1], { ik: 'off' }).gaps[0].length, limits.maxGap);
  assert.throws(() => wasm.inbetweenSync(clip, [0, limits.maxGap + 2]),
    /SILK fills at most 120 model frames \(4 s, \d+ frames of this clip; it was trained on up to 30\): add a key inside it/);

  const keys = [...range(0, 39), 160, 280];
  const out = path.join(tempDir(), 'cmu.bvh');
  cli('inbetween', cmuFile, '--keys', '0-39,160,280', '-o', out);
  const native = wasm.parseBvh(fs.readFileSync(out, 'utf8'), 'native.bvh');
  for (const [name, silk] of backends()) {
    const result = await silk.inbetween(clip, keys);
    assert.match(result.retargeting, RETARGETED, name);
    assert.match(result.retargeting, /, resampled from 120 fps to 30$/, name);
    assert.deepEqual(result.gaps, [{ startKey: 39, target: 160, length: 120 }, { startKey: 160, target: 280, length: 119 }]);
    checkFilled(clip, text, result, keys);
    const printed = wasm.parseBvh(result.clip.toBvh(), 'ours.bvh');
    const worst = maxRelativeDifference(printed.globalPositions(), native.globalPositions());
    assert.ok(worst <= 1e-4, `${name}: the CLI's in-between (${worst})`);
    // Again, from the retargeting measured the first time: the same clip.
    const again = await silk.inbetween(clip, keys);
    assert.deepEqual(again.clip.localRotations(), result.clip.localRotations(), `${name}: again`);
  }
});

test('a LaFAN1 excerpt at 30 fps: mapped by its own names, retargeted without resampling, on both backends', async () => {
  const text = fs.readFileSync(lafanFile, 'utf8');
  const clip = wasm.parseBvh(text, 'walk1.bvh');
  const { joints } = clip.mapping;
  assert.deepEqual([joints.hips, joints['left thigh'], joints['left shin'], joints['left foot'], joints['left toe'], joints['right thigh'], joints.head],
    ['Hips', 'LeftUpLeg', 'LeftLeg', 'LeftFoot', 'LeftToe', 'RightUpLeg', 'Head']);
  assert.deepEqual(['spine 1', 'spine 2', 'spine 3'].map((p) => joints[p]), ['Spine', 'Spine1', 'Spine2']);
  const limits = wasm.limitsFor(clip);
  assert.equal(limits.context, 10);
  assert.equal(limits.maxGap, 120);
  assert.equal(wasm.limitsFor(1 / 240).context, 80);

  const keys = [...range(300, 309), 340, 385];
  let first = null;
  for (const [name, silk] of backends()) {
    const result = await silk.inbetween(clip, keys);
    assert.match(result.retargeting, RETARGETED, name);
    assert.match(result.retargeting, /, at 30 fps$/, name);
    checkFilled(clip, text, result, keys);
    if (first) assert.ok(maxRelativeDifference(result.clip.globalPositions(), first) <= 1e-4, 'ort equals the wasm engine');
    first = result.clip.globalPositions();
  }
  // The model's own skeleton at 30 fps reaches it as it is.
  const bandai = wasm.parseBvh(fs.readFileSync(new URL('../../samples/bandai/dataset-2_walk_normal_001.bvh', import.meta.url), 'utf8'), 'walk.bvh');
  assert.equal(wasm.fitsDirectly(bandai), true);
  assert.equal(wasm.inbetweenSync(bandai, '0-9,40').retargeting, '');
  assert.equal(wasm.inbetweenSync(clip, keys, { method: 'interp' }).retargeting, '');
});

test('a user mapping: set on the clip or given for one run, a wrong joint is an Error naming the field', async () => {
  const text = fs.readFileSync(cmuFile, 'utf8');
  const clip = wasm.parseBvh(text, '131_01.bvh');
  const found = JSON.parse(clip.mapping.json);
  const keys = '0-39,160';
  const byFound = wasm.inbetweenSync(clip, keys).clip.localRotations();

  const wrong = { ...found, left: { ...found.left, thigh: 'Thigh' } };
  assert.throws(() => clip.setMapping(wrong), { message: "mapping: \"left.thigh\" names 'Thigh', which is not a joint of the clip" });
  assert.throws(() => clip.setMapping(JSON.stringify(wrong), 'cmu.json'), { message: "cmu.json: \"left.thigh\" names 'Thigh', which is not a joint of the clip" });
  assert.equal(clip.mapping.givenBy, '', 'a refused mapping changes nothing');
  for (const [name, silk] of backends()) {
    await assert.rejects(silk.inbetween(clip, keys, { mapping: wrong }),
      { message: "options.mapping: \"left.thigh\" names 'Thigh', which is not a joint of the clip" }, name);
    await assert.rejects(silk.inbetween(clip, keys, { mapping: { ...found, spine: ['Chest2', 'lowerback'] } }),
      /options\.mapping: spine: 'lowerback' does not hang below 'Chest2'/, name);
  }
  assert.throws(() => clip.setMapping(42), /a mapping is JSON text or an object, not number/);

  // A mapping of its own (no clavicles: the collars then follow the interpolation between the
  // keys) changes the in-between, on both backends alike; as an option it leaves the clip's
  // mapping as it was.
  const mine = { ...found, left: { ...found.left, clavicle: null }, right: { ...found.right, clavicle: null } };
  const byOption = await wasm.inbetween(clip, keys, { mapping: mine });
  assert.match(byOption.retargeting, RETARGETED);
  assert.notDeepEqual(byOption.clip.localRotations(), byFound);
  assert.equal(clip.mapping.parts.length, 22);
  clip.setMapping(mine, 'mine.json');
  assert.equal(clip.mapping.givenBy, 'mine.json');
  assert.equal(clip.mapping.joints['left clavicle'], undefined);
  assert.equal(clip.mapping.joints['left upper arm'], 'LeftShoulder');
  assert.equal(clip.mapping.parts.length, 20);
  assert.equal(clip.mapping.parts[0].reason, 'given by mine.json');
  for (const [name, silk] of backends()) {
    const set = await silk.inbetween(clip, keys);
    assert.ok(maxRelativeDifference(set.clip.globalPositions(), byOption.clip.globalPositions()) <= 1e-4, name);
    checkFilled(clip, text, set, [...range(0, 39), 160]);
    // The in-betweened clip keeps the mapping.
    assert.equal(set.clip.mapping.givenBy, 'mine.json');
  }
  clip.setMapping(null);
  assert.equal(clip.mapping.givenBy, '');
  assert.deepEqual(wasm.inbetweenSync(clip, keys).clip.localRotations(), byFound);
});

/** A chain of three joints: a root with position channels and two rotating joints above it. */
function chainBvh(frames) {
  const wave = (f, k) => (10 * Math.sin(f / k)).toFixed(4);
  const rows = Array.from({ length: frames }, (_, f) => `${wave(f, 3)} 90 0 ${wave(f, 5)} ${wave(f, 4)} 0 ${wave(f, 2)} 0 ${wave(f, 6)} 0 ${wave(f, 7)} 5`);
  return ['HIERARCHY', 'ROOT Base', '{', '  OFFSET 0 0 0', '  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation',
    '  JOINT Middle', '  {', '    OFFSET 0 10 0', '    CHANNELS 3 Zrotation Xrotation Yrotation', '    JOINT Tip', '    {',
    '      OFFSET 0 10 0', '      CHANNELS 3 Zrotation Xrotation Yrotation', '      End Site', '      {', '        OFFSET 0 5 0',
    '      }', '    }', '  }', '}', 'MOTION', `Frames: ${frames}`, 'Frame Time: 0.033333', ...rows, ''].join('\n');
}

test('a skeleton that is not a humanoid: no mapping, SILK refused with the reason, interpolation still works', async () => {
  const text = chainBvh(30);
  const clip = wasm.parseBvh(text, 'chain.bvh');
  assert.equal(clip.mapping, null);
  assert.match(clip.mappingError, /^not a humanoid: the skeleton has 1 chain end, and a body needs five \(head, two hands, two feet\)$/);
  for (const [name, silk] of backends()) {
    await assert.rejects(silk.inbetween(clip, '0-9,29'),
      { message: `SILK cannot run on this clip's skeleton: ${clip.mappingError} (interpolation and zero velocity still work)` }, name);
    const interp = await silk.inbetween(clip, '0-9,29', { method: 'interp' });
    assert.equal(interp.retargeting, '');
    checkFilled(clip, text, interp, [...range(0, 9), 29]);
  }
  assert.equal(wasm.fitsDirectly(clip), false);
  assert.throws(() => clip.setMapping({ hips: 'Base', spine: ['Middle'], neck: 'Tip', head: 'Tip', left: {}, right: {} }),
    /mapping: "left.upper_arm" is missing: expected the name of a joint/);
});

test('mirror averaging: options.mirror on both backends gives the CLI\'s --mirror on, and a bad value is refused', async () => {
  const text = fs.readFileSync(lafanFile, 'utf8');
  const clip = wasm.parseBvh(text, 'walk1.bvh');
  const keys = [...range(300, 309), 340, 385];
  assert.equal(typeof wasm.defaultMirror, 'boolean');
  const out = path.join(tempDir(), 'walk1-mirror.bvh');
  cli('inbetween', lafanFile, '--keys', '300-309,340,385', '--mirror', 'on', '-o', out);
  const native = wasm.parseBvh(fs.readFileSync(out, 'utf8'), 'native.bvh');
  for (const [name, silk] of backends()) {
    const averaged = await silk.inbetween(clip, keys, { mirror: true });
    const once = await silk.inbetween(clip, keys, { mirror: false });
    checkFilled(clip, text, averaged, keys);
    const printed = wasm.parseBvh(averaged.clip.toBvh(), 'ours.bvh');
    assert.ok(maxRelativeDifference(printed.globalPositions(), native.globalPositions()) <= 1e-4, `${name}: the CLI's`);
    assert.ok(maxRelativeDifference(averaged.clip.globalPositions(), once.clip.globalPositions()) > 1e-3, `${name}: two passes differ from one`);
    await assert.rejects(silk.inbetween(clip, keys, { mirror: 'yes' }), { message: "options.mirror is true or false, not the string 'yes'" });
  }
});
