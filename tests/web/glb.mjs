// Reading a .glb back as another tool would: three.js's GLTFLoader parses it, an AnimationMixer
// plays its animation, and the joints' world poses at a frame are read from the nodes' world
// matrices. Shared by tests/web/gltf.test.mjs and the app's browser test (the downloaded file).
import assert from 'node:assert/strict';
import * as THREE from 'three';
import { GLTFLoader } from 'three/addons/loaders/GLTFLoader.js';

/** The GLB header: magic 'glTF', version 2, and the length it declares (the file's). */
export function glbHeader(bytes) {
  const view = new DataView(bytes);
  return { magic: String.fromCharCode(...new Uint8Array(bytes, 0, 4)), version: view.getUint32(4, true), length: view.getUint32(8, true) };
}

/**
 * Parses a .glb (ArrayBuffer): { json (the file's own glTF JSON), parser (GLTFLoader's), animation, frames (keyframes
 * of every track: each must have the same), joints (the skin's nodes, or every node without a
 * skin, every node below the scene's top nodes, in the file's order), pose(f) } where pose(f) samples the animation at frame f (time
 * f × frameTime) and gives { positions, rotations } of those joints in the world (metres).
 */
export async function readGlb(bytes, frameTime) {
  const gltf = await new GLTFLoader().parseAsync(bytes, '');
  const { json } = gltf.parser;
  assert.equal(gltf.animations.length, 1, 'one animation');
  const [animation] = gltf.animations;
  const counts = new Set(animation.tracks.map((t) => t.times.length));
  assert.equal(counts.size, 1, `every track has the same keyframes (${[...counts]})`);
  const top = new Set(json.scenes[json.scene ?? 0].nodes);
  const indices = json.skins ? json.skins[0].joints : json.nodes.map((_, i) => i).filter((i) => !top.has(i));
  const joints = await Promise.all(indices.map((i) => gltf.parser.getDependency('node', i)));
  const mixer = new THREE.AnimationMixer(gltf.scene);
  // Played once and held at its end: a repeating action wraps the last frame's time to the first.
  const action = mixer.clipAction(animation).setLoop(THREE.LoopOnce);
  action.clampWhenFinished = true;
  action.play();
  return {
    json, parser: gltf.parser, animation, frames: [...counts][0], joints, nodes: indices.map((i) => json.nodes[i]),
    pose(f) {
      mixer.setTime(f * frameTime);
      gltf.scene.updateMatrixWorld(true);
      const positions = new Float64Array(joints.length * 3), rotations = new Float64Array(joints.length * 4);
      const p = new THREE.Vector3(), q = new THREE.Quaternion();
      joints.forEach((node, j) => {
        positions.set(node.getWorldPosition(p).toArray(), j * 3);
        node.getWorldQuaternion(q);
        rotations.set([q.w, q.x, q.y, q.z], j * 4);
      });
      return { positions, rotations };
    },
  };
}

/**
 * Asserts that a .glb holds the clip: its frame count and length, the joints by name and
 * parent, and at `frames` every joint's world position (in clip units: metres / scale, to
 * `tolerance` of them) and world rotation (to 1e-5) as the core's forward kinematics give them.
 */
export async function assertGlbMatchesClip(bytes, clip, { scale = 0.01, frames, tolerance = 1e-3, label = clip.name } = {}) {
  const header = glbHeader(bytes);
  assert.deepEqual(header, { magic: 'glTF', version: 2, length: bytes.byteLength }, `${label}: a GLB 2.0 file`);
  const glb = await readGlb(bytes, clip.frameTime);
  const { names, parents } = clip.skeleton;
  const J = names.length, F = clip.frames;
  assert.equal(glb.frames, F, `${label}: a keyframe per frame`);
  assert.ok(Math.abs(glb.animation.duration - (F - 1) * clip.frameTime) < 1e-5, `${label}: the animation lasts the clip`);
  assert.deepEqual(glb.nodes.map((n) => n.name), [...names], `${label}: the joints, named as in the clip`);
  // Each joint's parent node is its parent joint's (the roots hang from the armature's node).
  glb.joints.forEach((node, j) => {
    if (parents[j] >= 0) assert.equal(node.parent, glb.joints[parents[j]], `${label}: ${names[j]}'s parent is ${names[parents[j]]}`);
    else assert.ok(!glb.joints.includes(node.parent), `${label}: ${names[j]} is a root`);
  });
  const world = clip.globalPoses();
  for (const f of frames ?? [0, 1, Math.floor(F / 2), F - 1]) {
    const { positions, rotations } = glb.pose(f);
    for (let j = 0; j < J; ++j) {
      for (let k = 0; k < 3; ++k) {
        const want = world.positions[(f * J + j) * 3 + k], got = positions[j * 3 + k] / scale;
        assert.ok(Math.abs(got - want) <= tolerance * Math.max(1, Math.abs(want) / 100),
          `${label}: frame ${f}, ${names[j]}: world position ${'xyz'[k]} ${got} in the .glb, ${want} by the core's FK`);
      }
      let plus = 0, minus = 0;
      for (let k = 0; k < 4; ++k) {
        const a = rotations[j * 4 + k], b = world.rotations[(f * J + j) * 4 + k];
        plus = Math.max(plus, Math.abs(a - b));
        minus = Math.max(minus, Math.abs(a + b));
      }
      assert.ok(Math.min(plus, minus) < 1e-5, `${label}: frame ${f}, ${names[j]}: world rotation off by ${Math.min(plus, minus)}`);
    }
  }
  return glb;
}
