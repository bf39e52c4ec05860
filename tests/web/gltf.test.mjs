// 'silk-web/gltf' (web/gltf.js): a clip as .glb, read back by three.js's GLTFLoader and played by
// an AnimationMixer, holds the clip's frames, joints and poses: every joint's world position and
// rotation at a few frames as the core's forward kinematics give them. Rigs: a Bandai Namco
// sample (6 channels on every joint, ZXY), a LaFAN1 excerpt (ZYX, positions on the root only),
// a CMU take at 120 fps, a rig of every rotation order, the same LaFAN1 excerpt turned Z-up,
// and a single joint. The shared data through SILK_SHARED_DATA, default ../shared/data.
import assert from 'node:assert/strict';
import fs from 'node:fs';
import path from 'node:path';
import { after, before, test } from 'node:test';

import { createSilk } from '../../web/node.js';
import { motionOf, toGlb } from '../../web/gltf.js';
import { assertGlbMatchesClip, glbHeader } from './glb.mjs';
import { root, sharedData } from './support.mjs';

const walkFile = path.join(root, 'samples/bandai/dataset-2_walk_normal_001.bvh');
const lafanFile = path.join(sharedData, 'lafan1-excerpts/walk1_subject1__frames0-1799.bvh');
const cmuFile = path.join(sharedData, 'cmu/131_01.bvh');
let silk;

before(async () => {
  for (const f of [lafanFile, cmuFile]) assert.ok(fs.existsSync(f), `${f} is missing (SILK_SHARED_DATA)`);
  silk = await createSilk({ modelBytes: null });
});
after(() => silk?.dispose());

const parse = (file, name = path.basename(file)) => silk.parseBvh(fs.readFileSync(file, 'utf8'), name);

test('a Bandai Namco sample: frames, joints and poses of the .glb are the clip\'s (6-channel joints, ZXY)', async () => {
  const clip = parse(walkFile);
  const glb = await assertGlbMatchesClip(await toGlb(clip), clip, { frames: [0, 1, 100, 200, clip.frames - 1] });
  assert.equal(glb.animation.name, 'dataset-2_walk_normal_001');
  // A skin of every joint: tools read it as a skeleton (Blender: an armature).
  assert.equal(glb.json.skins.length, 1);
  assert.equal(glb.json.skins[0].joints.length, clip.skeleton.names.length);
  assert.ok(glb.joints.every((node) => node.isBone));
  // Positions move on the joints whose channels move them; joint_Root stays at the origin.
  const moved = new Set(glb.json.animations[0].channels.filter((c) => c.target.path === 'translation').map((c) => glb.json.nodes[c.target.node].name));
  assert.ok(moved.has('Hips') && !moved.has('joint_Root'), [...moved].join(', '));
  clip.dispose();
});

test('a LaFAN1 excerpt (ZYX, positions on the root only) and a CMU take at 120 fps', async () => {
  for (const file of [lafanFile, cmuFile]) {
    const clip = parse(file);
    const glb = await assertGlbMatchesClip(await toGlb(clip), clip);
    const translated = glb.json.animations[0].channels.filter((c) => c.target.path === 'translation');
    if (file === lafanFile) assert.deepEqual(translated.map((c) => glb.json.nodes[c.target.node].name), ['Hips'], 'only the root moves');
    clip.dispose();
  }
});

test('every rotation order, and a 6-channel joint below the root whose position moves', async () => {
  const orders = ['XYZ', 'XZY', 'YXZ', 'YZX', 'ZXY', 'ZYX'];
  const rotation = (order) => [...order].map((a) => `${a}rotation`).join(' ');
  let hierarchy = `HIERARCHY\nROOT Root\n{\n\tOFFSET 0 90 0\n\tCHANNELS 6 Xposition Yposition Zposition ${rotation('YXZ')}\n`;
  let close = '}\n', tabs = '\t';
  orders.forEach((order, i) => {
    const channels = i === 2 ? `CHANNELS 6 Zposition Xposition Yposition ${rotation(order)}` : `CHANNELS 3 ${rotation(order)}`;
    hierarchy += `${tabs}JOINT J${i}_${order}\n${tabs}{\n${tabs}\tOFFSET ${i % 2 ? 3 : 0} 10 ${i}\n${tabs}\t${channels}\n`;
    close = `${tabs}}\n${close}`;
    tabs += '\t';
  });
  hierarchy += `${tabs}End Site\n${tabs}{\n${tabs}\tOFFSET 0 5 0\n${tabs}}\n${close}`;
  // Each joint's last angle turns past 180 degrees and is written wrapped (179 then -178), as
  // capture files do: q and -q, one rotation, on either side.
  const wrap = (degrees) => ((degrees + 540) % 360) - 180;
  const values = (f) => [f, 90 + Math.sin(f), -2 * f, 10 * Math.sin(f), 20 + f, -30 * Math.cos(f),
    ...orders.flatMap((_, i) => [...(i === 2 ? [1 + Math.sin(f), 2, 10 + f / 4] : []), 40 * Math.sin(f + i), 25 * Math.cos(2 * f - i), wrap(150 + 9 * f + 4 * i)])];
  const text = `${hierarchy}MOTION\nFrames: 12\nFrame Time: 0.04\n${Array.from({ length: 12 }, (_, f) => values(f).map((v) => v.toFixed(4)).join(' ')).join('\n')}\n`;
  const clip = silk.parseBvh(text, 'orders.bvh');
  const glb = await assertGlbMatchesClip(await toGlb(clip, { scale: 1 }), clip, { scale: 1, frames: [0, 3, 7, 11] });
  // A sampler blends the stored quaternions: consecutive ones must lie on the same side (a
  // player that does not take the shorter way would spin the joint round otherwise).
  for (const { sampler, target } of glb.json.animations[0].channels.filter((c) => c.target.path === 'rotation')) {
    const q = (await glb.parser.getDependency('accessor', glb.json.animations[0].samplers[sampler].output)).array;
    for (let f = 1; f < q.length / 4; ++f) {
      const dot = q[f * 4] * q[f * 4 - 4] + q[f * 4 + 1] * q[f * 4 - 3] + q[f * 4 + 2] * q[f * 4 - 2] + q[f * 4 + 3] * q[f * 4 - 1];
      assert.ok(dot > 0, `${glb.json.nodes[target.node].name}: frames ${f - 1} and ${f} are stored on opposite sides (dot ${dot})`);
    }
  }
  clip.dispose();
});

test('a Z-up take comes out Y-up, glTF\'s up: the same world poses as the take before it was turned', async () => {
  const clip = parse(lafanFile), turned = clip.clone();
  const R = turned.localRotations(), P = turned.localPositions(), J = clip.skeleton.names.length;
  // The world turned +90 degrees about X (Y up becomes Z up), at the root of every frame.
  const s = Math.SQRT1_2;
  for (let f = 0; f < clip.frames; ++f) {
    const i = f * J, [w, x, y, z] = R.subarray(i * 4, i * 4 + 4);
    R.set([s * (w - x), s * (x + w), s * (y - z), s * (z + y)], i * 4);
    const [px, py, pz] = P.subarray(i * 3, i * 3 + 3);
    P.set([px, -pz, py], i * 3);
  }
  turned.setLocal(R, P);
  assert.equal(turned.mapping.up, '+Z');
  await assertGlbMatchesClip(await toGlb(turned), clip, { label: 'the turned take' });
  clip.dispose();
  turned.dispose();
});

test('motionOf: plain data (a Worker posts it) gives the same file as the clip; scale; refusals', async () => {
  const clip = parse(walkFile);
  const motion = structuredClone(motionOf(clip));
  assert.deepEqual(new Uint8Array(await toGlb(motion)), new Uint8Array(await toGlb(clip)));
  const inCentimetres = await toGlb(clip, { scale: 1 });
  await assertGlbMatchesClip(inCentimetres, clip, { scale: 1, frames: [5] });
  for (const scale of [0, -1, NaN, Infinity, '0.01'])
    await assert.rejects(toGlb(clip, { scale }), (e) => e instanceof RangeError && /toGlb's scale is .*: expected metres per clip unit/.test(e.message));
  clip.dispose();
});

test('a single joint: nodes and the animation, no skin (a skin needs a mesh, which needs a bone)', async () => {
  const text = 'HIERARCHY\nROOT Hips\n{\n\tOFFSET 0 0 0\n\tCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n' +
    '\tEnd Site\n\t{\n\t\tOFFSET 0 1 0\n\t}\n}\nMOTION\nFrames: 3\nFrame Time: 0.033333\n0 0 0 0 0 0\n1 2 3 10 20 30\n2 4 6 20 40 60\n';
  const clip = silk.parseBvh(text, 'one.bvh');
  const bytes = await toGlb(clip);
  assert.equal(glbHeader(bytes).magic, 'glTF');
  const glb = await assertGlbMatchesClip(bytes, clip, { frames: [0, 1, 2] });
  assert.equal(glb.json.skins, undefined);
  clip.dispose();
});
