// The wasm core through the package's API (web/silk.js) gives the native core's answers: the
// same in-betweens as `silk inbetween` (to 1e-4), the same parse errors word for word, forward
// kinematics that three.js agrees with, byte-identical untouched lines, the same metrics as a
// direct evaluation of their formulas, and the same network output on ONNX Runtime Web.
// Needs `scripts/build wasm` (web/dist/) and the native CLI (SILK_CLI, default build/release/silk).
import assert from 'node:assert/strict';
import fs from 'node:fs';
import path from 'node:path';
import { test } from 'node:test';
import * as THREE from 'three';
import { BVHLoader } from 'three/examples/jsm/loaders/BVHLoader.js';

import { createSilk } from '../../web/node.js';
import { ortBackend } from '../../web/ort.js';
import { root, silk as cli, silkCli, tempDir } from './support.mjs';

const TOLERANCE = 1e-4;
const tinyModel = path.join(root, 'models/fixtures/tiny.safetensors');
const walkFile = path.join(root, 'samples/bandai/dataset-2_walk_normal_001.bvh');
const walkText = fs.readFileSync(walkFile, 'utf8');

const silk = await createSilk({ modelBytes: fs.readFileSync(tinyModel), modelName: 'tiny.safetensors' });

function maxDifference(a, b) {
  assert.equal(a.length, b.length);
  let worst = 0;
  for (let i = 0; i < a.length; ++i) worst = Math.max(worst, Math.abs(a[i] - b[i]));
  return worst;
}

/**
 * Largest difference of two position arrays relative to their size (at least 1 cm): the
 * network runs in float32, so centimetres hundreds of them from the origin carry its ~1e-7
 * relative rounding a few hundred times over.
 */
function maxRelativeDifference(a, b) {
  assert.equal(a.length, b.length);
  let worst = 0;
  for (let i = 0; i < a.length; ++i) worst = Math.max(worst, Math.abs(a[i] - b[i]) / Math.max(1, Math.abs(b[i])));
  return worst;
}

/** Largest difference of two quaternion arrays, q and −q being the same rotation. */
function maxRotationDifference(a, b) {
  assert.equal(a.length, b.length);
  let worst = 0;
  for (let i = 0; i < a.length; i += 4) {
    let plus = 0, minus = 0;
    for (let k = 0; k < 4; ++k) {
      plus = Math.max(plus, Math.abs(a[i + k] - b[i + k]));
      minus = Math.max(minus, Math.abs(a[i + k] + b[i + k]));
    }
    worst = Math.max(worst, Math.min(plus, minus));
  }
  return worst;
}

/** The motion lines of BVH text (after "Frame Time:"). */
function motionLines(text) {
  const lines = text.split('\n');
  const start = lines.findIndex((l) => l.startsWith('Frame Time:')) + 1;
  return lines.slice(start).filter((l) => l.trim() !== '');
}

test('in-betweens equal the native CLI\'s, and untouched lines stay byte-identical', () => {
  const clip = silk.parseBvh(walkText, walkFile);
  const keys = '0-9,40,70,115';  // gaps of 30, 29 and 44 frames
  for (const method of ['interp', 'zero', 'silk']) {
    const out = path.join(tempDir(), `${method}.bvh`);
    cli('inbetween', walkFile, '--keys', keys, '--method', method, '--model', tinyModel, '-o', out);
    const native = silk.parseBvh(fs.readFileSync(out, 'utf8'), out);

    const result = silk.inbetweenSync(clip, keys, { method });
    assert.deepEqual(result.gaps.map((g) => [g.startKey, g.target, g.length]), [[9, 40, 30], [40, 70, 29], [70, 115, 44]]);
    // The CLI printed six decimals: compare what the package prints, read back the same way.
    const ours = silk.parseBvh(result.clip.toBvh(), 'ours.bvh');
    assert.ok(maxRotationDifference(ours.localRotations(), native.localRotations()) <= TOLERANCE, `${method}: local rotations`);
    assert.ok(maxRelativeDifference(ours.localPositions(), native.localPositions()) <= TOLERANCE, `${method}: local positions`);
    assert.ok(maxRelativeDifference(ours.globalPositions(), native.globalPositions()) <= TOLERANCE, `${method}: global positions`);
    // And the unprinted result is the printed one to print precision.
    assert.ok(maxDifference(result.clip.globalPositions(), ours.globalPositions()) <= 1e-3, `${method}: printing`);

    const input = motionLines(walkText), lines = motionLines(result.clip.toBvh());
    assert.equal(lines.length, clip.frames);
    for (let f = 0; f < clip.frames; ++f) {
      assert.equal(result.filled[f], (f > 9 && f < 115 && f !== 40 && f !== 70) ? 1 : 0, `filled[${f}]`);
      if (!result.filled[f]) assert.equal(lines[f], input[f], `${method}: frame ${f} is the input's line`);
    }
    const header = (t) => t.slice(0, t.indexOf('Frame Time:'));
    assert.equal(header(result.clip.toBvh()), header(walkText));
    // Printed anew, every line is the writer's, and reads back as the same clip.
    const fresh = silk.parseBvh(result.clip.toBvh({ fresh: true }), 'fresh.bvh');
    assert.ok(maxRelativeDifference(fresh.globalPositions(), ours.globalPositions()) <= 1e-6, `${method}: fresh`);
    assert.match(motionLines(result.clip.toBvh({ fresh: true }))[0], /^0\.000000 0\.000000 0\.000000 /);
  }
});

test('options.ik: every IK setting equals the CLI\'s --ik, silk.ikModes is frozen, a bad one is refused', async () => {
  assert.deepEqual([...silk.ikModes], ['off', 'limbs', 'limbs+feet']);
  assert.ok(Object.isFrozen(silk.ikModes));
  assert.equal(silk.defaultIk, 'limbs+feet');
  const clip = silk.parseBvh(walkText, walkFile);
  const keys = '0-9,40,70';
  const rotations = {};
  for (const ik of silk.ikModes) {
    const out = path.join(tempDir(), 'ik.bvh');
    cli('inbetween', walkFile, '--keys', keys, '--model', tinyModel, '--ik', ik, '-o', out);
    const native = silk.parseBvh(fs.readFileSync(out, 'utf8'), out);
    const ours = silk.parseBvh(silk.inbetweenSync(clip, keys, { ik }).clip.toBvh(), 'ours.bvh');
    assert.ok(maxRelativeDifference(ours.globalPositions(), native.globalPositions()) <= TOLERANCE, `${ik}: global positions`);
    rotations[ik] = silk.inbetweenSync(clip, keys, { ik }).clip.localRotations();
  }
  assert.notDeepEqual(rotations['limbs+feet'], rotations.off);
  assert.deepEqual(silk.inbetweenSync(clip, keys).clip.localRotations(), rotations['limbs+feet']);
  // The ort backend applies the same IK in the core after its network.
  const ort = await createSilk({ backend: ortBackend, modelUrl: tinyModel });
  for (const ik of ['off', 'limbs+feet']) {
    const b = await ort.inbetween(clip, keys, { ik });
    assert.ok(maxRelativeDifference(b.clip.globalPositions(), silk.inbetweenSync(clip, keys, { ik }).clip.globalPositions()) <= TOLERANCE, `ort ${ik}`);
  }
  ort.dispose();
  assert.throws(() => silk.inbetweenSync(clip, keys, { ik: 'feet' }), /unknown IK setting 'feet': expected off, limbs, limbs\+feet/);
  // interp ignores it.
  assert.deepEqual(silk.inbetweenSync(clip, keys, { method: 'interp', ik: 'off' }).clip.localRotations(),
                   silk.inbetweenSync(clip, keys, { method: 'interp' }).clip.localRotations());
});

test('re-in-betweening gives the same clip, leaves the input as it was, and works on an in-betweened clip', () => {
  const clip = silk.parseBvh(walkText, 'walk.bvh');
  const before = clip.localRotations();
  const first = silk.inbetweenSync(clip, [0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 30]);
  const again = silk.inbetweenSync(clip, Int32Array.from([0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 30]));
  assert.deepEqual(again.clip.localRotations(), first.clip.localRotations());
  assert.deepEqual(clip.localRotations(), before);
  // An in-betweened clip in-betweens again, and prints both runs' frames anew.
  const twice = silk.inbetweenSync(first.clip, '30-39,60');
  const lines = motionLines(twice.clip.toBvh()), input = motionLines(walkText);
  for (let f = 0; f < clip.frames; ++f) {
    const changed = (f > 9 && f < 30) || (f > 39 && f < 60);
    if (!changed) assert.equal(lines[f], input[f], `frame ${f}`);
  }
  assert.notEqual(lines[20], input[20]);
  assert.notEqual(lines[50], input[50]);
});

test('the ort backend (ONNX Runtime Web) gives the wasm engine\'s in-betweens', async () => {
  const ort = await createSilk({ backend: ortBackend, modelUrl: tinyModel });
  assert.equal(ort.backend, 'ort');
  const clip = silk.parseBvh(walkText, 'walk.bvh');
  for (const keys of ['0-9,15', '0-9,40,70,115', '100-109,155']) {
    const a = silk.inbetweenSync(clip, keys), b = await ort.inbetween(clip, keys);
    assert.deepEqual(b.filled, a.filled);
    assert.ok(maxRotationDifference(b.clip.localRotations(), a.clip.localRotations()) <= TOLERANCE, keys);
    assert.ok(maxRelativeDifference(b.clip.globalPositions(), a.clip.globalPositions()) <= TOLERANCE, keys);
  }
  assert.throws(() => ort.inbetweenSync(clip, '0-9,15'), /asynchronously: use inbetween/);
  const interp = await ort.inbetween(clip, '0-9,15', { method: 'interp' });  // no network: wasm
  assert.deepEqual(interp.clip.localRotations(), silk.inbetweenSync(clip, '0-9,15', { method: 'interp' }).clip.localRotations());
  ort.dispose();
});

test('every malformed BVH file is refused with the native reader\'s message, as an Error', () => {
  const dir = 'tests/data/malformed';
  const files = fs.readdirSync(path.join(root, dir)).filter((f) => f.endsWith('.bvh')).sort();
  assert.ok(files.length >= 20);
  for (const file of files) {
    const name = `${dir}/${file}`;
    let nativeMessage = null;
    try {
      cli('info', path.join(root, name));
    } catch (e) {
      nativeMessage = e.stderr.trim().replace(/^silk: /, '').replace(path.join(root, name), name);
    }
    assert.ok(nativeMessage, `${file}: the CLI refuses it`);
    assert.throws(() => silk.parseBvh(fs.readFileSync(path.join(root, name), 'utf8'), name),
      (e) => e instanceof Error && e.message === nativeMessage, `${file}: ${nativeMessage}`);
  }
  assert.match(nativeMessageOf(silk, 'walk.bvh', 'HIERARCHY\nROOT Hips\n{\n'), /^walk\.bvh:3: expected 'OFFSET'/);
});

function nativeMessageOf(s, name, text) {
  try {
    s.parseBvh(text, name);
  } catch (e) {
    return e.message;
  }
  return null;
}

test('bad keys, methods and skeletons are refused with the core\'s messages', () => {
  const clip = silk.parseBvh(walkText, 'walk.bvh');
  assert.throws(() => silk.parseKeys('0-9,5-3', clip.frames), { message: "keys '0-9,5-3': the range '5-3' runs backwards" });
  assert.throws(() => silk.inbetweenSync(clip, '0,300'), /past the clip's last frame \(272\)/);
  // Keys as numbers are read as the same text would be.
  assert.throws(() => silk.inbetweenSync(clip, [0, 300]), { message: "keys '0,300': frame 300 is past the clip's last frame (272)" });
  assert.throws(() => silk.inbetweenSync(clip, [5, 3]), /keys '5,3': '3' does not come after frame 5 \(keys must increase\)/);
  assert.equal(silk.maxGap, 120);
  assert.throws(() => silk.inbetweenSync(clip, '0-9,200'), /190 frames; SILK fills at most 120/);
  assert.throws(() => silk.inbetweenSync(clip, '0-9,20', { method: 'cubic' }), /unknown method 'cubic'/);
  const other = silk.parseBvh(twoJointBvh([[0, 90, 0, 0, 0, 0, 0, 0, 0], [1, 90, 0, 0, 0, 0, 0, 0, 0], [2, 90, 0, 0, 0, 0, 0, 0, 0]]), 'two.bvh');
  assert.throws(() => silk.inbetweenSync(other, '0,2'), /^Error: SILK cannot run on this clip's skeleton: not a humanoid: .*\(interpolation and zero velocity still work\)$/);
  assert.equal(silk.inbetweenSync(other, '0,2', { method: 'interp' }).gaps.length, 1);  // interpolation needs no model
});

test('forward kinematics agrees with three.js BVHLoader', () => {
  const clip = silk.parseBvh(walkText, 'walk.bvh');
  const { names } = clip.skeleton, J = names.length;
  const global = clip.globalPoses();
  const loaded = new BVHLoader().parse(walkText);
  const bones = new Map(loaded.skeleton.bones.map((b) => [b.name, b]));
  const tracks = new Map(loaded.clip.tracks.map((t) => [t.name, t.values]));
  // three.js adds a joint's position channels to its OFFSET; BVH (and the core) let them
  // replace it: its tracks are offset + channels, so the offset comes off again here.
  const offsets = new Map([...bones].map(([name, bone]) => [name, bone.position.clone()]));
  const world = new THREE.Vector3(), q = new THREE.Quaternion();
  for (const f of [0, 1, 77, 150, clip.frames - 1]) {
    for (const [name, bone] of bones) {
      const p = tracks.get(`${name}.position`), r = tracks.get(`${name}.quaternion`);
      if (p) bone.position.fromArray(p, 3 * f).sub(offsets.get(name));
      if (r) bone.quaternion.fromArray(r, 4 * f);
    }
    loaded.skeleton.bones[0].updateMatrixWorld(true);
    for (let j = 0; j < J; ++j) {
      const bone = bones.get(names[j]);
      bone.getWorldPosition(world);
      const ours = global.positions.subarray(3 * (f * J + j), 3 * (f * J + j) + 3);
      assert.ok(maxDifference(ours, world.toArray()) <= 1e-3, `frame ${f}, ${names[j]} position`);
      bone.getWorldQuaternion(q);
      const w = global.rotations.subarray(4 * (f * J + j), 4 * (f * J + j) + 4);  // (w, x, y, z)
      assert.ok(maxRotationDifference([w[0], w[1], w[2], w[3]], [q.w, q.x, q.y, q.z]) <= 1e-5, `frame ${f}, ${names[j]} rotation`);
    }
  }
});

/** A two-joint clip: ROOT Hips (6 channels), JOINT Spine (3 rotation channels), an End Site. */
function twoJointBvh(frames) {
  return ['HIERARCHY', 'ROOT Hips', '{', '  OFFSET 0 0 0', '  CHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation',
    '  JOINT Spine', '  {', '    OFFSET 0 10 0', '    CHANNELS 3 Zrotation Yrotation Xrotation', '    End Site', '    {',
    '      OFFSET 0 5 0', '    }', '  }', '}', 'MOTION', `Frames: ${frames.length}`, 'Frame Time: 0.033333',
    ...frames.map((v) => v.join(' ')), ''].join('\n');
}

test('setLocal: the same poses change nothing, a changed frame alone is reprinted, impossible poses are refused', () => {
  const text = twoJointBvh([[0, 90, 0, 0, 0, 0, 0, 0, 0], [1, 91, 0, 10, 0, 0, 5, 0, 0], [2, 92, 0, 20, 0, 0, 10, 0, 0]]);
  const clip = silk.parseBvh(text, 'two.bvh');
  assert.deepEqual(clip.skeleton.channels, ['Xposition Yposition Zposition Zrotation Yrotation Xrotation', 'Zrotation Yrotation Xrotation']);
  assert.deepEqual([...clip.skeleton.parents], [-1, 0]);
  const r = clip.localRotations(), p = clip.localPositions();
  clip.setLocal(r, p);
  clip.setLocal(r);  // positions left out: kept
  assert.equal(clip.toBvh(), text);

  p[3 * 2 * 2 + 0] = 5;  // frame 2, Hips x
  clip.setLocal(r, p);
  const lines = clip.toBvh().split('\n'), before = text.split('\n');
  assert.equal(lines.length, before.length);
  const changed = lines.map((l, i) => l !== before[i]).map((c, i) => (c ? i : -1)).filter((i) => i >= 0);
  assert.deepEqual(changed, [before.length - 2]);
  assert.match(lines.at(-2), /^5\.000000 92\.000000 /);

  const moved = clip.localPositions();
  moved[3 * 1 + 1] = 11;  // frame 0, Spine y: Spine has no position channels
  assert.throws(() => clip.setLocal(r, moved), /two\.bvh: frame 0, joint 'Spine': the joint has no position channels/);
  const bad = clip.localRotations();
  bad[0] = NaN;
  assert.throws(() => clip.setLocal(bad), /frame 0, joint 'Hips': the pose is not finite/);
  assert.throws(() => clip.setLocal(r.subarray(4)), /two\.bvh: local rotations: expected 24 numbers, found 20/);
});

// The metrics' formulas evaluated directly (docs/benchmarks.md, "Metrics"): one norm per frame, NPSS from the
// real part of a full complex DFT.
function referenceL2q(a, b, J) {
  let sum = 0;
  const F = a.length / (4 * J);
  for (let f = 0; f < F; ++f) {
    let d = 0;
    for (let i = 4 * J * f; i < 4 * J * (f + 1); ++i) d += (a[i] - b[i]) ** 2;
    sum += Math.sqrt(d);
  }
  return sum / F;
}

function referenceL2p(a, b, J, std) {
  let sum = 0;
  const F = a.length / (3 * J);
  for (let f = 0; f < F; ++f) {
    let d = 0;
    for (let i = 0; i < 3 * J; ++i) d += ((a[3 * J * f + i] - b[3 * J * f + i]) / std[i]) ** 2;
    sum += Math.sqrt(d);
  }
  return sum / F;
}

function referenceNpss(a, b, J, L) {
  const spectrum = (x) => {
    const power = x.map((_, k) => x.reduce((s, v, t) => s + v * Math.cos((2 * Math.PI * k * t) / L), 0) ** 2);
    const total = power.reduce((s, v) => s + v, 0);
    let c = 0;
    return { total, cumulative: power.map((v) => (c += v / total)) };
  };
  let weighted = 0, weights = 0;
  for (let s = 0; s < a.length / (4 * J * L); ++s)
    for (let d = 0; d < 4 * J; ++d) {
      const at = (q) => Array.from({ length: L }, (_, t) => q[4 * J * (s * L + t) + d]);
      const truth = spectrum(at(a)), prediction = spectrum(at(b));
      if (truth.total === 0) continue;
      weighted += truth.total * truth.cumulative.reduce((e, v, k) => e + Math.abs(prediction.cumulative[k] - v), 0);
      weights += truth.total;
    }
  return weighted / weights;
}

test('metrics equal their formulas on an interpolated window', () => {
  const clip = silk.parseBvh(walkText, 'walk.bvh');
  const J = clip.skeleton.names.length, L = 30;
  const filled = silk.inbetweenSync(clip, `0-9,${10 + L}`, { method: 'interp' }).clip;
  // The L transition frames of the truth and of the prediction, as global poses.
  const cut = (poses, n) => poses.subarray(n * J * 10, n * J * (10 + L));
  const truth = clip.globalPoses(), prediction = filled.globalPoses();
  const qt = cut(truth.rotations, 4), qp = cut(prediction.rotations, 4);
  const pt = cut(truth.positions, 3), pp = cut(prediction.positions, 3);
  const std = Float64Array.from({ length: 3 * J }, (_, i) => 1 + (i % 7));

  const close = (a, b) => Math.abs(a - b) <= 1e-9 * Math.max(1, Math.abs(b));
  const l2q = silk.metrics.l2q(qt, qp, J), l2p = silk.metrics.l2p(pt, pp, J, std), npss = silk.metrics.npss(qt, qp, J, L);
  assert.ok(l2q > 0.01 && close(l2q, referenceL2q(qt, qp, J)), `L2Q ${l2q}`);
  assert.ok(l2p > 0.01 && close(l2p, referenceL2p(pt, pp, J, std)), `L2P ${l2p}`);
  assert.ok(npss > 0 && close(npss, referenceNpss(qt, qp, J, L)), `NPSS ${npss}`);
  assert.equal(silk.metrics.l2q(qt, qt, J), 0);
  assert.throws(() => silk.metrics.npss(qt, qp, J, 7), /NPSS: 30 frames are not a whole number of 7-frame windows/);
  assert.throws(() => silk.metrics.l2p(pt, pp, J, std.subarray(3)), /L2P std: expected 66 numbers, found 63/);
});

test('clips report their skeleton, profile and timing; disposed clips refuse use', () => {
  const clip = silk.parseBvh(walkText, 'walk.bvh');
  assert.equal(clip.frames, 273);
  assert.ok(Math.abs(clip.frameTime - 0.0333333) < 1e-12);
  assert.equal(clip.skeleton.names.length, 22);
  assert.equal(clip.skeleton.names[1], 'Hips');
  assert.equal(clip.skeleton.offsets.length, 66);
  assert.deepEqual({ ...clip.profile, forward: [...clip.profile.forward] },
    { name: 'bandai-namco', known: true, hip: 1, forward: [0, 0, 1], message: '' });
  assert.equal(clip.localRotations().length, 273 * 22 * 4);
  assert.equal(clip.localPositions().length, 273 * 22 * 3);
  assert.equal(silk.model.preset, 'tiny');
  assert.equal(silk.model.source, 'tiny.safetensors');
  assert.equal(silk.model.outputMode, 'absolute');  // the fixture predates the key: absolute rows
  const copy = clip.clone();
  clip.dispose();
  assert.throws(() => clip.frames, /disposed/);
  assert.equal(copy.frames, 273);
  assert.ok(fs.existsSync(silkCli), `the native CLI is at ${silkCli}`);
});
