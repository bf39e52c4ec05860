// The app's figures (web/app/body.js), built in Node from real rigs through the package: every
// bone gets a limb (or a torso segment) and every joint of the body a ball; limbs are slim
// whatever their length (no ball-shaped finger, no swollen stretched bone); left and right
// follow the core's mapping; a frame shown puts each limb from its parent joint to its joint.
// Rigs: a Bandai Namco sample, a LaFAN1 excerpt, a CMU take (fingers, zero-length bones), a
// stretched copy and a skeleton that is not a humanoid.
import assert from 'node:assert/strict';
import fs from 'node:fs';
import path from 'node:path';
import { after, before, test } from 'node:test';
import * as THREE from 'three';

import { Body } from '../../web/app/body.js';
import { createSilk } from '../../web/node.js';
import { root, sharedData } from './support.mjs';

const rigs = {
  bandai: path.join(root, 'samples/bandai/dataset-2_walk_normal_001.bvh'),
  lafan: path.join(sharedData, 'lafan1-excerpts/walk1_subject1__frames0-1799.bvh'),
  cmu: path.join(sharedData, 'cmu/131_01.bvh'),
};
let silk;

before(async () => {
  for (const f of Object.values(rigs)) assert.ok(fs.existsSync(f), `${f} is missing (SILK_SHARED_DATA)`);
  silk = await createSilk({ modelBytes: null });
});
after(() => silk?.dispose());

/** A clip's figure as the viewer makes it (the Worker's height: the first frame's vertical extent). */
function figure(clip) {
  const positions = Float32Array.from(clip.globalPositions()), J = clip.skeleton.names.length;
  const ys = Array.from({ length: J }, (_, j) => positions[j * 3 + 1]);
  const height = Math.max(...ys) - Math.min(...ys);
  const body = new Body(new THREE.Scene(), {
    parents: Array.from(clip.skeleton.parents), positions, height, parts: clip.mapping?.parts ?? null, hip: clip.profile.hip,
    material: new THREE.MeshStandardMaterial(),
  });
  body.positions = positions;
  const length = (j, f = 0) => Math.hypot(...[0, 1, 2].map((k) => positions[(f * J + j) * 3 + k] - positions[(f * J + body.parents[j]) * 3 + k]));
  return { body, height, length, positions, J };
}

/**
 * Asserts every limb longer than wide (its diameter at most 0.6 of its length: a ball's would be
 * its whole length) and none thicker than the cap; the torso's bones are as wide as the torso.
 */
function assertSlim({ body, height, length }, label) {
  for (const j of body.limbBones) {
    const r = body.radius[j], L = length(j);
    if (body.torso[j]) {
      assert.ok(Math.abs(r - 0.085 * height) < 1e-9, `${label}: joint ${j}'s bone is the torso's, as wide as the torso`);
      continue;
    }
    assert.ok(r <= 0.045 * height + 1e-9, `${label}: joint ${j}'s limb is ${r} thick, more than the cap (${0.045 * height})`);
    assert.ok(r <= 0.3 * L + 1e-9, `${label}: joint ${j}'s limb (${L} long) is ${r} thick: a blob`);
  }
}

test('every bone a limb or a torso segment, every joint of the body a ball; limbs slim at any length', () => {
  for (const [rig, file] of Object.entries(rigs)) {
    const clip = silk.parseBvh(fs.readFileSync(file, 'utf8'), path.basename(file));
    const shape = figure(clip);
    const { body, J } = shape;
    const below = rig === 'bandai' ? J - 1 : J;  // Bandai Namco's joint_Root stands at the origin, above the hips
    assert.equal(body.shown.length, below, `${rig}: a ball per joint of the body`);
    assert.equal(body.limbBones.length + body.tubeBones.length, below - 1, `${rig}: a limb or a torso segment per bone`);
    assert.equal(body.limbs.count + body.tubes.count, below - 1);
    assert.equal(body.joints.count, below);
    assert.ok(body.tubeBones.length >= 1, `${rig}: the torso is a column`);
    assert.ok(body.head >= 0 && body.ball[body.head] > 0.05 * shape.height, `${rig}: a head`);
    assertSlim(shape, rig);
    clip.dispose();
  }
});

test('a stretched bone does not swell, and a skeleton without a mapping gets slim limbs too', () => {
  const clip = silk.parseBvh(fs.readFileSync(rigs.lafan, 'utf8'), 'lafan.bvh');
  const shape = figure(clip);
  const foreArm = clip.skeleton.names.indexOf('LeftForeArm');
  const before = shape.body.radius[foreArm];
  // The forearm's bone (to LeftForeArm from LeftArm) drawn 5 times the figure's height long.
  const J = shape.J, P = shape.positions.slice(0, J * 3), dir = [0, 1, 2].map((k) => P[foreArm * 3 + k] - P[clip.skeleton.parents[foreArm] * 3 + k]);
  const scale = (5 * shape.height) / Math.hypot(...dir);
  const moved = Float32Array.from(P);
  for (let j = 0; j < J; ++j) {
    let k = j;
    while (k >= 0 && k !== foreArm) k = clip.skeleton.parents[k];
    if (k === foreArm) for (let c = 0; c < 3; ++c) moved[j * 3 + c] += dir[c] * (scale - 1);
  }
  const stretched = new Body(new THREE.Scene(), {
    parents: Array.from(clip.skeleton.parents), positions: moved, height: shape.height, parts: clip.mapping.parts, hip: clip.profile.hip,
    material: new THREE.MeshStandardMaterial(),
  });
  assert.ok(stretched.radius[foreArm] <= 0.045 * shape.height + 1e-9, `a 5-height bone is ${stretched.radius[foreArm]} thick`);
  assert.ok(stretched.radius[foreArm] > before, 'it is the thickest limb it may be');

  const stick = silk.parseBvh('HIERARCHY\nROOT Pelvis\n{\n\tOFFSET 0 0 0\n\tCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n' +
    '\tJOINT Neck\n\t{\n\t\tOFFSET 0 50 0\n\t\tCHANNELS 3 Zrotation Xrotation Yrotation\n\t\tJOINT Tip\n\t\t{\n\t\t\tOFFSET 0 2 0\n\t\t\tCHANNELS 3 Zrotation Xrotation Yrotation\n' +
    '\t\t\tEnd Site\n\t\t\t{\n\t\t\t\tOFFSET 0 1 0\n\t\t\t}\n\t\t}\n\t}\n}\nMOTION\nFrames: 2\nFrame Time: 0.033333\n0 90 0 0 0 0 0 0 0 0 0 0\n1 90 0 0 10 0 0 5 0 0 5 0\n', 'stick.bvh');
  assert.equal(stick.mapping, null);
  const plain = figure(stick);
  assert.deepEqual(plain.body.sides, ['middle', 'middle', 'middle']);
  assert.equal(plain.body.tubeBones.length, 0);
  assertSlim(plain, 'stick');
  assert.ok(plain.body.radius[2] <= 0.3 * 2, 'the 2 cm tip stays a slim limb');
  for (const c of [clip, stick]) c.dispose();
});

test('left and right by the core\'s mapping, down to the fingers', () => {
  const expected = {
    bandai: (name) => (/_L$/.test(name) ? 'left' : /_R$/.test(name) ? 'right' : 'middle'),
    lafan: (name) => (/^Left/.test(name) ? 'left' : /^Right/.test(name) ? 'right' : 'middle'),
    // CMU: LHipJoint and RHipJoint, between the hips and the thighs, belong to the middle;
    // everything from the thighs and the collars out (fingers, thumbs) to its side.
    cmu: (name) => (/^(Left|L[A-Z]|lhand)/.test(name) && name !== 'LHipJoint' ? 'left'
      : /^(Right|R[A-Z]|rhand)/.test(name) && name !== 'RHipJoint' ? 'right' : 'middle'),
  };
  for (const [rig, file] of Object.entries(rigs)) {
    const clip = silk.parseBvh(fs.readFileSync(file, 'utf8'), path.basename(file));
    const { body } = figure(clip);
    const want = clip.skeleton.names.map(expected[rig]);
    assert.deepEqual(body.sides, want, rig);
    // The palette paints by side: the left hand light, the right dark.
    body.setPalette({ left: 0xffffff, middle: 0x808080, right: 0x000000 });
    const ball = (name) => body.joints.instanceColor.getX(body.shown.indexOf(clip.skeleton.names.indexOf(name)));
    const hand = (side) => clip.mapping.joints[`${side} hand`];
    assert.ok(ball(hand('left')) === 1 && ball(hand('right')) === 0, `${rig}: the hands' colours`);
    clip.dispose();
  }
});

test('a frame shown: each limb runs from its parent joint to its joint; the head sits above its joint', () => {
  const clip = silk.parseBvh(fs.readFileSync(rigs.bandai, 'utf8'), 'walk.bvh');
  const shape = figure(clip);
  const { body } = shape;
  body.offset.set(10, 0, -5);  // side by side
  const f = 100;
  body.show(f);
  const m = new THREE.Matrix4(), p = new THREE.Vector3(), q = new THREE.Quaternion(), s = new THREE.Vector3(), tip = new THREE.Vector3();
  body.limbBones.forEach((j, i) => {
    body.limbs.getMatrixAt(i, m);
    m.decompose(p, q, s);
    assert.ok(p.distanceTo(body.joint(f, body.parents[j])) < 1e-3, `limb ${i} starts at its parent joint`);
    assert.ok(tip.set(0, 1, 0).applyMatrix4(m).distanceTo(body.joint(f, j)) < 1e-3, `limb ${i} ends at its joint`);
    assert.ok(Math.abs(s.x - body.radius[j]) < 1e-4, `limb ${i} is as thick as sized`);
  });
  body.joints.getMatrixAt(body.shown.indexOf(body.head), m);
  m.decompose(p, q, s);
  const neck = body.joint(f, body.parents[body.head]), head = body.joint(f, body.head);
  assert.ok(p.y > head.y && p.distanceTo(head) > 0.5 * s.x && neck.distanceTo(p) > neck.distanceTo(head), 'the head above the neck');
  clip.dispose();
});
