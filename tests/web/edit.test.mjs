// The edit API of the npm package on real takes (Bandai Namco samples and LaFAN1 excerpts):
// clip.setPose, clip.turnJoint, clip.moveFrames and clip.reach change the clip in place as the
// core's set_pose, turn_joint, move_frames and reach do (a set pose reads back, a turned joint
// and what hangs below it turn in the world, a move is a rigid motion of every joint, a hand or
// foot reaches its target), toBvh() reprints exactly the frames they
// changed; silk.joinClips lays two takes (of one rig or of two) end to end, aligned, with a
// transition that SILK fills on both backends and that differs from interpolation. Wrong
// arguments are refused with messages naming what was passed.
// Needs `scripts/build wasm` (web/dist/) and the shared data (SILK_SHARED_DATA, default
// ../shared/data beside the project).
import assert from 'node:assert/strict';
import fs from 'node:fs';
import path from 'node:path';
import { test } from 'node:test';

import { createSilk } from '../../web/node.js';
import { bothBackends, root, sharedData } from './support.mjs';

const sample = (name) => path.join(root, 'samples/bandai', name);
const walkFile = sample('dataset-2_walk_normal_001.bvh');  // 273 frames, 22 joints
const runFile = sample('dataset-2_run_normal_001.bvh');  // 68 frames
const lafanFile = path.join(sharedData, 'lafan1-excerpts/walk1_subject1__frames0-1799.bvh');
const lafanShortFile = path.join(sharedData, 'lafan1-excerpts/dance1_subject2__frames0-9.bvh');  // 10 frames
const text = (file) => fs.readFileSync(file, 'utf8');
const ENDS = ['left hand', 'right hand', 'left foot', 'right foot'];

let wasm, ort;
bothBackends([lafanFile, lafanShortFile], (made) => ({ wasm, ort } = made));

/** The takes the edits run on: a Bandai Namco sample and a LaFAN1 excerpt (another rig). */
const takes = () => [[walkFile, 'walk.bvh'], [lafanFile, 'lafan.bvh']];

/** The motion lines of BVH text (after "Frame Time:"). */
function motionLines(bvh) {
  const lines = bvh.split('\n');
  const start = lines.findIndex((l) => l.startsWith('Frame Time:')) + 1;
  return lines.slice(start).filter((l) => l.trim() !== '');
}

/** The frames whose BVH line differs between two texts of the same frame count. */
function changedLines(before, after) {
  const a = motionLines(before), b = motionLines(after);
  assert.equal(b.length, a.length);
  return a.flatMap((line, f) => (line === b[f] ? [] : [f]));
}

/** Quaternion (w, x, y, z) at `q[i..]` applied to v. */
function rotate(q, i, v) {
  const [w, x, y, z] = [q[i], q[i + 1], q[i + 2], q[i + 3]];
  const t = [2 * (y * v[2] - z * v[1]), 2 * (z * v[0] - x * v[2]), 2 * (x * v[1] - y * v[0])];
  return [v[0] + w * t[0] + y * t[2] - z * t[1], v[1] + w * t[1] + z * t[0] - x * t[2], v[2] + w * t[2] + x * t[1] - y * t[0]];
}

/** Rotation of v by `angle` about the unit axis `up` (Rodrigues). */
function turn(v, up, angle) {
  const c = Math.cos(angle), s = Math.sin(angle), d = v[0] * up[0] + v[1] * up[1] + v[2] * up[2];
  const cross = [up[1] * v[2] - up[2] * v[1], up[2] * v[0] - up[0] * v[2], up[0] * v[1] - up[1] * v[0]];
  return [0, 1, 2].map((k) => v[k] * c + cross[k] * s + up[k] * d * (1 - c));
}

/** The product a · b of quaternions (w, x, y, z). */
function mul([aw, ax, ay, az], [bw, bx, by, bz]) {
  return [aw * bw - ax * bx - ay * by - az * bz, aw * bx + ax * bw + ay * bz - az * by,
    aw * by - ax * bz + ay * bw + az * bx, aw * bz + ax * by - ay * bx + az * bw];
}

/** The angle in radians between two rotations (w, x, y, z), q and −q being one. */
const rotationAngle = (a, b) => 2 * Math.asin(Math.min(1, Math.hypot(...mul([a[0], -a[1], -a[2], -a[3]], b).slice(1))));

const point = (positions, frame, joints, j) => Array.from(positions.subarray(3 * (frame * joints + j), 3 * (frame * joints + j) + 3));
const distance = (a, b) => Math.hypot(a[0] - b[0], a[1] - b[1], a[2] - b[2]);
const onGround = (v, up) => {
  const d = v[0] * up[0] + v[1] * up[1] + v[2] * up[2];
  return v.map((x, k) => x - d * up[k]);
};

/**
 * Where the character faces at `frame`: the hips' forward axis (`mapping`'s, default the
 * clip's own) on the ground, unit length.
 */
function heading(clip, frame, mapping = clip.mapping) {
  const J = clip.skeleton.names.length, hips = clip.skeleton.names.indexOf(mapping.joints.hips);
  const f = onGround(rotate(clip.globalPoses().rotations, 4 * (frame * J + hips), mapping.forward), mapping.upVector);
  const n = Math.hypot(...f);
  return f.map((x) => x / n);
}

function maxDifference(a, b) {
  assert.equal(a.length, b.length);
  let worst = 0;
  for (let i = 0; i < a.length; ++i) worst = Math.max(worst, Math.abs(a[i] - b[i]));
  return worst;
}

test('setPose: a frame takes another frame\'s pose, only its line is reprinted, and wrong poses name the joint', () => {
  for (const [file, name] of takes()) {
    const source = text(file), clip = wasm.parseBvh(source, name);
    const J = clip.skeleton.names.length, rotations = clip.localRotations(), positions = clip.localPositions();
    const from = 10, to = 3;
    clip.setPose(to, rotations.subarray(4 * from * J, 4 * (from + 1) * J), positions.subarray(3 * from * J, 3 * (from + 1) * J));
    const after = clip.localRotations(), world = clip.globalPositions();
    assert.ok(maxDifference(after.subarray(4 * to * J, 4 * (to + 1) * J), rotations.subarray(4 * from * J, 4 * (from + 1) * J)) < 1e-12, name);
    assert.ok(maxDifference(world.subarray(3 * to * J, 3 * (to + 1) * J), world.subarray(3 * from * J, 3 * (from + 1) * J)) < 1e-9, name);
    const bvh = clip.toBvh();
    assert.deepEqual(changedLines(source, bvh), [to], `${name}: only the set frame is reprinted`);
    const reread = wasm.parseBvh(bvh, 'reread.bvh').globalPositions();
    assert.ok(maxDifference(reread.subarray(3 * to * J, 3 * (to + 1) * J), world.subarray(3 * to * J, 3 * (to + 1) * J)) < 1e-2, `${name}: the file holds the pose`);

    // One joint turned, positions left out: they stay; the joint's children move with it.
    const single = Float64Array.from(after.subarray(4 * 20 * J, 4 * 21 * J));
    const elbow = clip.skeleton.names.indexOf(clip.mapping.joints['left forearm']);
    const hand = clip.skeleton.names.indexOf(clip.mapping.joints['left hand']);
    single.set([Math.cos(0.3), Math.sin(0.3), 0, 0], 4 * elbow);
    const handBefore = point(clip.globalPositions(), 20, J, hand);
    clip.setPose(20, single);
    assert.deepEqual(Array.from(clip.localPositions().subarray(3 * 20 * J, 3 * 21 * J)), Array.from(positions.subarray(3 * 20 * J, 3 * 21 * J)));
    assert.ok(distance(point(clip.globalPositions(), 20, J, hand), handBefore) > 1, `${name}: the hand follows its elbow`);
    assert.deepEqual(changedLines(source, clip.toBvh()), [to, 20]);
    clip.dispose();
  }
});

test('setPose refuses what it cannot hold, naming the joint and what was passed, and leaves the clip as it was', () => {
  const source = text(lafanShortFile), clip = wasm.parseBvh(source, 'dance.bvh');  // LaFAN1: positions of the root only
  const { names, channels } = clip.skeleton, J = names.length;
  const rotations = clip.localRotations().slice(0, 4 * J), positions = clip.localPositions().slice(0, 3 * J);
  const fixed = channels.findIndex((c) => !c.includes('position'));
  assert.ok(fixed > 0, 'a joint without position channels');

  const stretched = rotations.slice();
  stretched.set([1.1, 0, 0, 0], 4 * fixed);
  assert.throws(() => clip.setPose(5, stretched),
    { message: `dance.bvh: set pose: the rotation of '${names[fixed]}' has length 1.100000, more than 0.001000 from a unit quaternion` });
  const moved = positions.slice();
  moved[3 * fixed] += 1;
  assert.throws(() => clip.setPose(5, rotations, moved),
    { message: `dance.bvh: set pose: '${names[fixed]}' has no position channels, so its position is its offset` });
  const notFinite = positions.slice();
  notFinite[1] = NaN;
  assert.throws(() => clip.setPose(5, rotations, notFinite), { message: `dance.bvh: set pose: the position of '${names[0]}' is not finite` });
  assert.throws(() => clip.setPose(10, rotations), { message: "dance.bvh: set pose: frames 10 to 10 are not within the clip's 10 frames" });
  assert.throws(() => clip.setPose(-1, rotations), { message: "dance.bvh: set pose: frames -1 to -1 are not within the clip's 10 frames" });
  assert.throws(() => clip.setPose(1.5, rotations), { name: 'TypeError', message: "dance.bvh: setPose's frame is the number 1.5: expected a frame number" });
  assert.throws(() => clip.setPose('3', rotations), { name: 'TypeError', message: "dance.bvh: setPose's frame is the string '3': expected a frame number" });
  assert.throws(() => clip.setPose(3, rotations.subarray(4)), { message: `dance.bvh: setPose's rotations: expected ${4 * J} numbers, found ${4 * J - 4}` });
  assert.throws(() => clip.setPose(3, undefined), { message: `dance.bvh: setPose's rotations: expected ${4 * J} numbers (an array or a typed array), found undefined` });
  assert.throws(() => clip.setPose(3, rotations, 'xyz'),
    { message: `dance.bvh: setPose's positions: expected ${3 * J} numbers (an array or a typed array), found the string 'xyz'` });
  assert.equal(clip.toBvh(), source, 'every refused pose left the clip as it was');
  clip.dispose();

  // A joint with position channels only cannot turn: its line would lose the turn.
  const slide = wasm.parseBvh(['HIERARCHY', 'ROOT A', '{', '  OFFSET 0 0 0', '  CHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation',
    '  JOINT B', '  {', '    OFFSET 10 0 0', '    CHANNELS 3 Xposition Yposition Zposition', '    End Site', '    {', '      OFFSET 0 5 0', '    }', '  }', '}',
    'MOTION', 'Frames: 2', 'Frame Time: 0.0333333', '1 2 3 0 0 0 10 0 0', '1 2 3 0 0 0 10 0 0', ''].join('\n'), 'slide.bvh');
  assert.throws(() => slide.setPose(1, [1, 0, 0, 0, Math.cos(0.2), Math.sin(0.2), 0, 0]),
    { message: "slide.bvh: set pose: 'B' has no rotation channels, so it cannot turn" });
  slide.setPose(1, [1, 0, 0, 0, 1, 0, 0, 0], [0, 0, 0, 12, 0, 0]);
  assert.equal(motionLines(slide.toBvh())[1], '0.000000 0.000000 0.000000 0.000000 0.000000 0.000000 12.000000 0.000000 0.000000');
  slide.dispose();
});

test('turnJoint: the joint and what hangs below it turn by the world rotation about it, nothing else; only its frame is reprinted', () => {
  for (const [file, name] of takes()) {
    const source = text(file), clip = wasm.parseBvh(source, name);
    const { names, parents } = clip.skeleton, J = names.length, f = 30;
    const elbow = names.indexOf(clip.mapping.joints['left forearm']), hand = names.indexOf(clip.mapping.joints['left hand']);
    const below = (j) => { for (let k = j; k >= 0; k = parents[k]) if (k === elbow) return true; return false; };
    const before = clip.globalPoses(), local = clip.localRotations();
    const axis = [0.3, 1, -0.4].map((x, _, v) => x / Math.hypot(...v));
    const R = [Math.cos(0.4), ...axis.map((x) => x * Math.sin(0.4))];  // 46° in the world
    clip.turnJoint(f, elbow, R);
    const after = clip.globalPoses();
    const q = (r, j) => Array.from(r.subarray(4 * (f * J + j), 4 * (f * J + j) + 4));
    const pivot = point(before.positions, f, J, elbow);
    for (let j = 0; j < J; ++j) {
      const was = point(before.positions, f, J, j), is = point(after.positions, f, J, j);
      if (below(j)) {
        // The world turn, not a local one: the elbow's parents are turned in this frame.
        assert.ok(rotationAngle(q(after.rotations, j), mul(R, q(before.rotations, j))) < 1e-7, `${name}: ${names[j]} turned by R`);
        const want = rotate(R, 0, was.map((x, k) => x - pivot[k])).map((x, k) => x + pivot[k]);
        assert.ok(distance(is, want) < 1e-6, `${name}: ${names[j]} turned about the elbow`);
      } else {
        assert.deepEqual(q(after.rotations, j), q(before.rotations, j), `${name}: ${names[j]} keeps its world rotation`);
        assert.deepEqual(is, was, `${name}: ${names[j]} stays`);
      }
    }
    assert.ok(distance(point(after.positions, f, J, hand), point(before.positions, f, J, hand)) > 1, `${name}: the hand moved`);
    const turned = clip.localRotations();
    for (let i = 0; i < turned.length; ++i)
      if (Math.floor(i / 4) !== f * J + elbow) assert.equal(turned[i], local[i], `${name}: only the elbow's local rotation changes`);
    assert.deepEqual(changedLines(source, clip.toBvh()), [f], `${name}: only the turned frame is reprinted`);
    // By name, the same turn.
    const byName = wasm.parseBvh(source, name);
    byName.turnJoint(f, names[elbow], R);
    assert.deepEqual(byName.localRotations(), turned);
    byName.dispose();
    clip.dispose();
  }
});

test('turnJoint refuses a frame, a joint or a turn it cannot take, naming them, and leaves the clip as it was', () => {
  const source = text(walkFile), clip = wasm.parseBvh(source, 'walk.bvh');
  const R = [Math.cos(0.2), Math.sin(0.2), 0, 0];
  assert.throws(() => clip.turnJoint(273, 3, R), { message: "walk.bvh: turn joint: frames 273 to 273 are not within the clip's 273 frames" });
  assert.throws(() => clip.turnJoint(1.5, 3, R), { name: 'TypeError', message: "walk.bvh: turnJoint's frame is the number 1.5: expected a frame number" });
  assert.throws(() => clip.turnJoint(5, 22, R), { message: 'walk.bvh: turn joint: the clip has no joint 22: its 22 joints are 0 to 21' });
  assert.throws(() => clip.turnJoint(5, -1, R), { message: 'walk.bvh: turn joint: the clip has no joint -1: its 22 joints are 0 to 21' });
  assert.throws(() => clip.turnJoint(5, 'Elbow', R), { message: "walk.bvh: turn joint: the clip has no joint named 'Elbow'" });
  assert.throws(() => clip.turnJoint(5, null, R), { name: 'TypeError', message: "walk.bvh: turnJoint's joint is null: expected a joint's index or name" });
  assert.throws(() => clip.turnJoint(5, 3, [1, 0, 0]), { message: "walk.bvh: turnJoint's turn: expected 4 numbers, found 3" });
  assert.throws(() => clip.turnJoint(5, 3, [1.1, 0, 0, 0]),
    { message: "walk.bvh: turn joint: the turn of 'Chest' has length 1.100000, more than 0.001000 from a unit quaternion" });
  assert.throws(() => clip.turnJoint(5, 3, [NaN, 0, 0, 0]), { message: /walk\.bvh: turn joint: the turn of 'Chest' has length -?nan/ });
  assert.equal(clip.toBvh(), source, 'every refusal left the clip as it was');
  clip.dispose();

  const slide = wasm.parseBvh(['HIERARCHY', 'ROOT A', '{', '  OFFSET 0 0 0', '  CHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation',
    '  JOINT B', '  {', '    OFFSET 10 0 0', '    CHANNELS 3 Xposition Yposition Zposition', '    End Site', '    {', '      OFFSET 0 5 0', '    }', '  }', '}',
    'MOTION', 'Frames: 2', 'Frame Time: 0.0333333', '1 2 3 0 0 0 10 0 0', '1 2 3 0 0 0 10 0 0', ''].join('\n'), 'slide.bvh');
  assert.throws(() => slide.turnJoint(1, 'B', R), { message: "slide.bvh: turn joint: 'B' has no rotation channels, so it cannot turn" });
  slide.turnJoint(1, 'A', R);  // the root has them
  assert.ok(rotationAngle(Array.from(slide.localRotations().subarray(8, 12)), R) < 1e-12);  // frame 1, joint 0
  slide.dispose();
});

test('moveFrames: every joint of the moved frames is the rigid transform of where it was; the others and their lines stay', () => {
  for (const [file, name] of takes()) {
    const source = text(file), clip = wasm.parseBvh(source, name);
    const J = clip.skeleton.names.length, F = clip.frames, up = clip.mapping.upVector;
    assert.deepEqual(up, [0, 1, 0], name);
    const hips = clip.skeleton.names.indexOf(clip.mapping.joints.hips);
    const first = 100, last = F - 1, yaw = 0.7, shift = [50, 20, -30];
    const old = clip.globalPositions();
    const pivot = onGround(point(old, first, J, hips), up);
    clip.moveFrames(first, last, { pivot, yaw, shift });
    const now = clip.globalPositions(), move = onGround(shift, up);
    let worst = 0;
    for (let f = 0; f < F; ++f) {
      for (let j = 0; j < J; ++j) {
        const p = point(old, f, J, j);
        const expected = f < first ? p : turn(p.map((x, k) => x - pivot[k]), up, yaw).map((x, k) => x + pivot[k] + move[k]);
        worst = Math.max(worst, distance(point(now, f, J, j), expected));
      }
    }
    assert.ok(worst < 1e-6, `${name}: rigid within ${worst}`);
    // The facing turns by yaw too (counter-clockwise seen from above: +Y toward the viewer).
    const original = wasm.parseBvh(source, 'original.bvh');
    const h0 = heading(original, first), h1 = heading(clip, first);
    const angle = Math.atan2(up[0] * (h0[1] * h1[2] - h0[2] * h1[1]) + up[1] * (h0[2] * h1[0] - h0[0] * h1[2]) + up[2] * (h0[0] * h1[1] - h0[1] * h1[0]),
      h0[0] * h1[0] + h0[1] * h1[1] + h0[2] * h1[2]);
    assert.ok(Math.abs(angle - yaw) < 1e-9, `${name}: turned by ${angle}`);
    original.dispose();
    const changed = changedLines(source, clip.toBvh());
    assert.deepEqual(changed, Array.from({ length: F - first }, (_, i) => first + i), `${name}: exactly the moved frames are reprinted`);
    clip.dispose();
  }
});

test('moveFrames: defaults, a clip without a mapping turns about +Y, and wrong arguments are named', () => {
  // Two joints, no humanoid: no mapping, so +Y is the vertical.
  const chain = ['HIERARCHY', 'ROOT A', '{', '  OFFSET 0 0 0', '  CHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation',
    '  JOINT B', '  {', '    OFFSET 10 0 0', '    CHANNELS 3 Zrotation Yrotation Xrotation', '    End Site', '    {', '      OFFSET 0 5 0', '    }', '  }', '}',
    'MOTION', 'Frames: 2', 'Frame Time: 0.0333333', '1 2 3 0 0 0 0 0 0', '1 2 3 0 0 0 0 0 0', ''].join('\n');
  const clip = wasm.parseBvh(chain, 'chain.bvh');
  assert.equal(clip.mapping, null);
  clip.moveFrames(1, 1, { yaw: Math.PI / 2 });  // about the origin
  const p = clip.globalPositions();
  assert.ok(distance(point(p, 1, 2, 0), [3, 2, -1]) < 1e-9 && distance(point(p, 1, 2, 1), [3, 2, -11]) < 1e-9, Array.from(p).join());
  assert.ok(distance(point(p, 0, 2, 1), [11, 2, 3]) < 1e-12);
  clip.moveFrames(0, 1);  // nothing to move: nothing reprinted
  assert.deepEqual(changedLines(chain, clip.toBvh()), [1]);

  const run = wasm.parseBvh(text(runFile), 'run.bvh');
  assert.throws(() => run.moveFrames(5, 3), { message: "run.bvh: move frames: frames 5 to 3 are not within the clip's 68 frames" });
  assert.throws(() => run.moveFrames(0, 68), { message: "run.bvh: move frames: frames 0 to 68 are not within the clip's 68 frames" });
  assert.throws(() => run.moveFrames(0, 'end'), { name: 'TypeError', message: "run.bvh: moveFrames' last frame is the string 'end': expected a frame number" });
  assert.throws(() => run.moveFrames(0, 5, 0.5),
    { name: 'TypeError', message: "run.bvh: moveFrames' options are an object such as { pivot: [0, 0, 0], yaw: 0.5, shift: [10, 0, 0] }, not the number 0.5" });
  assert.throws(() => run.moveFrames(0, 5, { pivot: [1, 2] }), { message: "run.bvh: moveFrames' pivot is an array of 2 items: expected [x, y, z], 3 finite numbers" });
  assert.throws(() => run.moveFrames(0, 5, { shift: [1, NaN, 2] }), { message: "run.bvh: moveFrames' shift is an array of 3 items: expected [x, y, z], 3 finite numbers" });
  assert.throws(() => run.moveFrames(0, 5, { yaw: '90deg' }), { message: "run.bvh: moveFrames' yaw is the string '90deg': expected a finite angle in radians" });
  assert.equal(run.toBvh(), text(runFile));
  clip.dispose();
  run.dispose();
});

test('reach: each hand and foot reaches a target within its reach; out of reach the limb points at it; other frames stay', () => {
  for (const [file, name] of takes()) {
    const source = text(file), clip = wasm.parseBvh(source, name);
    const { names } = clip.skeleton, J = names.length, frame = 40;
    const index = (part) => names.indexOf(clip.mapping.joints[part]);
    const changed = [];
    for (const [i, end] of ENDS.entries()) {
      const [side, kind] = end.split(' ');
      const upper = index(`${side} ${kind === 'hand' ? 'upper arm' : 'thigh'}`), tip = index(end);
      const f = frame + i;
      const before = clip.globalPoses();
      const from = point(before.positions, f, J, upper), at = point(before.positions, f, J, tip);
      // A third of the way toward the limb's root and a little to the side: within reach.
      const target = at.map((x, k) => x + (from[k] - x) / 3 + (k === 0 ? 3 : 0));
      clip.reach(f, end, target);
      const after = clip.globalPoses();
      assert.ok(distance(point(after.positions, f, J, tip), target) < 1e-6, `${name}: the ${end} is at its target`);
      assert.ok(maxDifference(after.rotations.subarray(4 * (f * J + tip), 4 * (f * J + tip + 1)),
        before.rotations.subarray(4 * (f * J + tip), 4 * (f * J + tip + 1))) < 1e-9, `${name}: the ${end} keeps its rotation`);
      changed.push(f);
    }
    // Far out of reach: the limb straightens toward the target.
    const upper = index('right upper arm'), hand = index('right hand'), f = 60;
    const from = point(clip.globalPositions(), f, J, upper);
    const target = from.map((x, k) => x + [400, 50, -300][k]);
    clip.reach(f, 'right hand', target);
    const at = point(clip.globalPositions(), f, J, hand);
    const along = [0, 1, 2].reduce((s, k) => s + (at[k] - from[k]) * (target[k] - from[k]), 0) / (distance(at, from) * distance(target, from));
    assert.ok(along > 1 - 1e-6, `${name}: the arm points at the target (cos ${along})`);
    changed.push(f);
    assert.deepEqual(changedLines(source, clip.toBvh()), changed, `${name}: exactly the reached frames are reprinted`);
    clip.dispose();
  }
});

test('reach refuses an unknown limb, a bad target, a frame outside the clip and a skeleton with no body parts', () => {
  const source = text(runFile), run = wasm.parseBvh(source, 'run.bvh');
  assert.throws(() => run.reach(3, 'left paw', [0, 0, 0]),
    { message: "run.bvh: reach: unknown limb 'left paw': expected left hand, right hand, left foot or right foot" });
  assert.throws(() => run.reach(3, 2, [0, 0, 0]),
    { name: 'TypeError', message: "run.bvh: reach's limb is the number 2: expected 'left hand', 'right hand', 'left foot' or 'right foot'" });
  assert.throws(() => run.reach(3, 'left hand', { x: 1, y: 2, z: 3 }), { message: "run.bvh: reach's target is an object: expected [x, y, z], 3 finite numbers" });
  assert.throws(() => run.reach(3, 'left hand', [0, Infinity, 0]), { message: "run.bvh: reach's target is an array of 3 items: expected [x, y, z], 3 finite numbers" });
  assert.throws(() => run.reach(99, 'left hand', [0, 0, 0]), { message: "run.bvh: reach: frames 99 to 99 are not within the clip's 68 frames" });
  assert.equal(run.toBvh(), source);
  const chain = wasm.parseBvh(['HIERARCHY', 'ROOT A', '{', '  OFFSET 0 0 0', '  CHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation',
    '  End Site', '  {', '    OFFSET 0 5 0', '  }', '}', 'MOTION', 'Frames: 1', 'Frame Time: 0.0333333', '0 0 0 0 0 0', ''].join('\n'), 'chain.bvh');
  assert.throws(() => chain.reach(0, 'left foot', [0, 0, 0]),
    { message: `chain.bvh: reach: the skeleton has no body parts to find the left foot by: ${chain.mappingError}` });
  run.dispose();
  chain.dispose();
});

/**
 * The checks of a join of a then b: frames, keys, a's frames as they were, b's start facing
 * where a ends facing; returns b's frame count in the join.
 */
function checkJoin(a, b, joined, transition) {
  const bFrames = Math.abs(b.frameTime - a.frameTime) <= 1e-4 * a.frameTime ? b.frames  // one rate within 0.01 %
    : 1 + Math.floor((b.frames - 1) * b.frameTime / a.frameTime + 1e-9);  // resampled to a's rate
  const { clip } = joined, J = a.skeleton.names.length;
  assert.equal(clip.frames, a.frames + transition + bFrames);
  assert.equal(joined.transitionStart, a.frames);
  assert.equal(joined.transitionFrames, transition);
  assert.ok(joined.keys instanceof Int32Array);
  assert.deepEqual(Array.from(joined.keys), [...Array(a.frames).keys(), ...Array.from({ length: bFrames }, (_, i) => a.frames + transition + i)]);
  assert.deepEqual(clip.skeleton.names, a.skeleton.names);
  assert.equal(clip.frameTime, a.frameTime);
  assert.deepEqual(clip.localRotations().subarray(0, 4 * a.frames * J), a.localRotations(), 'a\'s frames are a\'s');
  // Each take faces along its own mapping's forward axis (measured from its motion); a take
  // of another rig comes onto a's skeleton, and then faces along a's.
  const sameRig = b.skeleton.names.join() === a.skeleton.names.join();
  const start = a.frames + transition, fa = heading(a, a.frames - 1), fb = heading(clip, start, sameRig ? b.mapping : a.mapping);
  assert.ok(fa[0] * fb[0] + fa[1] * fb[1] + fa[2] * fb[2] > 1 - 1e-9, 'b starts facing where a ends facing');
  // Where a's hips would be after the transition at their speed over a's last five frames.
  const hips = a.skeleton.names.indexOf(a.mapping.joints.hips), up = a.mapping.upVector, g = a.globalPositions();
  const end = onGround(point(g, a.frames - 1, J, hips), up), back = onGround(point(g, a.frames - 6, J, hips), up);
  const expected = end.map((x, k) => x + (x - back[k]) / 5 * (transition + 1));
  assert.ok(distance(onGround(point(clip.globalPositions(), start, J, hips), up), expected) < 1e-6, 'b starts where a\'s hips would be');
  return bFrames;
}

test('joinClips of two takes of one rig: aligned, the transition filled by SILK on both backends, unlike interpolation', async () => {
  const a = wasm.parseBvh(text(walkFile), 'walk.bvh'), b = wasm.parseBvh(text(runFile), 'run.bvh');
  const joined = wasm.joinClips(a, b);
  assert.equal(joined.clip.name, 'walk.bvh + run.bvh');
  checkJoin(a, b, joined, 30);
  const J = a.skeleton.names.length, start = joined.transitionStart, end = start + joined.transitionFrames;
  const interp = wasm.inbetweenSync(joined.clip, joined.keys, { method: 'interp' }).clip.globalPositions();
  const keyRotations = joined.clip.localRotations();
  for (const [name, silk] of [['wasm', wasm], ['ort', ort]]) {
    const result = await silk.inbetween(joined.clip, joined.keys);
    assert.deepEqual(result.gaps, [{ startKey: start - 1, target: end, length: 30 }], name);
    assert.equal(result.filled.reduce((s, x) => s + x, 0), 30);
    const rotations = result.clip.localRotations(), positions = result.clip.globalPositions();
    assert.ok(positions.every(Number.isFinite), name);
    for (const f of [0, start - 1, end, joined.clip.frames - 1])
      assert.deepEqual(rotations.subarray(4 * f * J, 4 * (f + 1) * J), keyRotations.subarray(4 * f * J, 4 * (f + 1) * J), `${name}: key ${f}`);
    const gap = (p) => p.subarray(3 * start * J, 3 * end * J);
    const differs = maxDifference(gap(positions), gap(interp));
    assert.ok(differs > 1, `${name}: the transition differs from interpolation (${differs})`);
    // The whole join prints as one BVH of its frames.
    assert.equal(wasm.parseBvh(result.clip.toBvh(), 'joined.bvh').frames, joined.clip.frames);
    result.clip.dispose();
  }
  // The join is the caller's: it outlives its inputs, and they it.
  a.dispose();
  assert.equal(joined.clip.frames, 273 + 30 + 68);
  joined.clip.dispose();
  assert.equal(b.frames, 68);
  b.dispose();
});

test('joinClips of two rigs: the second take retargeted onto the first\'s skeleton through the model\'s, filled on both backends', async () => {
  const walk = wasm.parseBvh(text(walkFile), 'walk.bvh'), lafan = wasm.parseBvh(text(lafanShortFile), 'dance.bvh');
  const long = wasm.parseBvh(text(lafanFile), 'lafan.bvh');
  for (const [a, b, transition] of [[walk, long, 20], [long, walk, 30], [walk, lafan, 15]]) {
    const joined = wasm.joinClips(a, b, { transition });
    const label = joined.clip.name;
    checkJoin(a, b, joined, transition);
    const J = a.skeleton.names.length, start = joined.transitionStart, end = start + transition;
    const positions = joined.clip.globalPositions();
    assert.ok(positions.every(Number.isFinite), label);
    // b, on a's skeleton: a's bone lengths, so the standing height of its hips is a's.
    const hips = a.skeleton.names.indexOf(a.mapping.joints.hips);
    const height = (p, f) => p[3 * (f * J + hips) + 1];
    assert.ok(Math.abs(height(positions, end) / height(positions, start - 1) - 1) < 0.25, `${label}: hips at a's height`);
    const interp = wasm.inbetweenSync(joined.clip, joined.keys, { method: 'interp' }).clip.globalPositions();
    for (const [name, silk] of [['wasm', wasm], ['ort', ort]]) {
      const result = await silk.inbetween(joined.clip, joined.keys);
      assert.deepEqual(result.gaps, [{ startKey: start - 1, target: end, length: transition }], `${label} on ${name}`);
      const filled = result.clip.globalPositions();
      assert.ok(filled.every(Number.isFinite), `${label} on ${name}`);
      assert.ok(maxDifference(filled.subarray(3 * start * J, 3 * end * J), interp.subarray(3 * start * J, 3 * end * J)) > 1, `${label} on ${name}: not interpolation`);
      result.clip.dispose();
    }
    joined.clip.dispose();
  }
  for (const c of [walk, lafan, long]) c.dispose();
});

test('joinClips refuses wrong arguments, naming them, and other rigs without a model', async () => {
  const a = wasm.parseBvh(text(runFile), 'run.bvh'), b = wasm.parseBvh(text(lafanShortFile), 'dance.bvh');
  for (const [transition, what] of [[0, 'the number 0'], [2.5, 'the number 2.5'], ['30', "the string '30'"], [-3, 'the number -3']])
    assert.throws(() => wasm.joinClips(a, a, { transition }),
      { name: 'RangeError', message: `joinClips' transition is ${what}: expected a whole number of frames, at least 1` });
  assert.throws(() => wasm.joinClips(a, a, 30), { name: 'TypeError', message: "joinClips' options are an object such as { transition: 30 }, not the number 30" });
  assert.throws(() => wasm.joinClips(a, 'dance.bvh'),
    { name: 'TypeError', message: "expected a Clip (from silk.parseBvh or silk.inbetween), got the string 'dance.bvh'" });
  const chain = wasm.parseBvh(['HIERARCHY', 'ROOT A', '{', '  OFFSET 0 0 0', '  CHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation',
    '  End Site', '  {', '    OFFSET 0 5 0', '  }', '}', 'MOTION', 'Frames: 1', 'Frame Time: 0.0333333', '0 0 0 0 0 0', ''].join('\n'), 'chain.bvh');
  assert.throws(() => wasm.joinClips(a, chain), { message: `join: the second clip 'chain.bvh' has no body parts to align: ${chain.mappingError}` });
  assert.throws(() => wasm.joinClips(chain, a), { message: `join: the first clip 'chain.bvh' has no body parts to align: ${chain.mappingError}` });
  const none = await createSilk({ modelBytes: null });
  assert.throws(() => none.joinClips(a, b),
    { message: "join: 'dance.bvh' is of another skeleton than 'run.bvh', and joining other rigs retargets through the model's skeleton: no model is loaded" });
  const same = none.joinClips(a, a, { transition: 5 });  // one rig needs no model
  assert.equal(same.clip.frames, 68 + 5 + 68);
  same.clip.dispose();
  none.dispose();
  for (const c of [a, b, chain]) c.dispose();
});
