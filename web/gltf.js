// A clip as binary glTF (.glb): its skeleton as a skin and its motion as one animation, for
// three.js, Blender and other tools. An import of its own ('silk-web/gltf'), like 'silk-web/ort':
// three.js, an optional peer dependency, is loaded when toGlb() first runs, so silk-web alone
// never needs it and a bundle that does not import this file leaves three.js out.
//
//   import { motionOf, toGlb } from 'silk-web/gltf';
//   const glb = await toGlb(clip);                 // ArrayBuffer; or toGlb(motionOf(clip)) elsewhere
//
// The poses are the core's (clip.localRotations(), clip.localPositions()): rotation orders and
// position channels of the BVH are already resolved there, nothing of BVH is read here.

/**
 * What toGlb reads of a clip, as plain data (structured-cloneable: a Worker that owns the clip
 * can post it, transferring the arrays, to a page that has three.js): { name, frameTime, names,
 * parents, offsets, hip, up, rotations (F·J·4, w x y z), positions (F·J·3) }.
 */
export function motionOf(clip) {
  const { names, parents, offsets } = clip.skeleton;
  return {
    name: clip.name,
    frameTime: clip.frameTime,
    names: [...names],
    parents: Int32Array.from(parents),
    offsets: Float64Array.from(offsets),
    hip: clip.profile.hip,
    // The world's up as the core's mapping found it; +Y (glTF's) for a clip without one.
    up: clip.mapping ? Array.from(clip.mapping.upVector) : [0, 1, 0],
    rotations: clip.localRotations(),
    positions: clip.localPositions(),
  };
}

/**
 * Binary glTF of a clip (a Clip, or motionOf(clip)): one node per joint (named as in the clip)
 * forming the skin of a stand-in mesh, and one animation, named as the clip, with a keyframe
 * per frame: every joint's rotation, and the translation of each joint whose position moves.
 * The rest pose is the skeleton's (offsets, no rotation). `scale` is metres per clip unit
 * (glTF's unit is the metre): 0.01 by default, for clips in centimetres as Bandai Namco's and
 * LaFAN1's. A clip whose up is not +Y is turned so that it is, at the skeleton's top node.
 */
export async function toGlb(source, { scale = 0.01 } = {}) {
  if (typeof scale !== 'number' || !(scale > 0) || !Number.isFinite(scale))
    throw new RangeError(`toGlb's scale is ${String(scale)}: expected metres per clip unit, a positive number such as 0.01`);
  const motion = isMotion(source) ? source : motionOf(source);
  const [THREE, { GLTFExporter }] = await loadThree();
  const { scene, animation } = buildScene(THREE, motion, scale);
  provideFileReader();
  return new GLTFExporter().parseAsync(scene, { binary: true, animations: [animation], onlyVisible: false });
}

/** three.js and its exporter; a missing three.js is named with the way to install it. */
async function loadThree() {
  try {
    return await Promise.all([import('three'), import('three/addons/exporters/GLTFExporter.js')]);
  } catch (e) {
    throw new Error(`toGlb needs three.js, an optional peer dependency of silk-web (npm install three): ${e.message}`, { cause: e });
  }
}

function isMotion(source) {
  return source !== null && typeof source === 'object' && ArrayBuffer.isView(source.rotations) && Array.isArray(source.names);
}

/** The three.js scene of a motion: an armature node with the bones and the skinned stand-in mesh, and the animation. */
function buildScene(THREE, motion, scale) {
  const { names, parents, offsets, rotations, positions, frameTime } = motion;
  const J = names.length, F = Math.floor(rotations.length / (4 * J));
  if (J === 0 || F < 1 || positions.length !== F * J * 3 || parents.length !== J || offsets.length !== J * 3)
    throw new Error(`${motion.name}: the motion's arrays do not match its ${J} joints`);
  const clipName = motion.name.replace(/\.bvh$/i, '');

  const armature = new THREE.Group();
  armature.name = clipName;
  const up = new THREE.Vector3().fromArray(motion.up).normalize();
  armature.quaternion.setFromUnitVectors(up, new THREE.Vector3(0, 1, 0));
  const bones = names.map((name, j) => {
    const bone = new THREE.Bone();
    bone.name = name;
    bone.position.fromArray(offsets, j * 3).multiplyScalar(scale);
    return bone;
  });
  bones.forEach((bone, j) => (parents[j] >= 0 ? bones[parents[j]] : armature).add(bone));
  // A skin needs a mesh; a skeleton without a bone in the body (one joint) is exported as nodes.
  const geometry = standIn(THREE, motion, scale);
  if (geometry.getAttribute('position').count > 0) {
    const mesh = new THREE.SkinnedMesh(geometry, new THREE.MeshStandardMaterial({ color: 0xb0b8c4, roughness: 0.7 }));
    mesh.name = `${clipName} (bones)`;
    armature.add(mesh);
    armature.updateMatrixWorld(true);
    mesh.bind(new THREE.Skeleton(bones));  // bound in the rest pose, as the bones stand now
  }

  const times = Float32Array.from({ length: F }, (_, f) => f * frameTime);
  const tracks = [];
  for (let j = 0; j < J; ++j) {
    // Tracks name their bone by uuid: joint names may repeat or hold characters three.js's
    // track names reserve ('.', ':', '/').
    tracks.push(new THREE.QuaternionKeyframeTrack(`${bones[j].uuid}.quaternion`, times, quaternions(rotations, F, J, j)));
    const moved = translations(positions, offsets, F, J, j, scale);
    if (moved) tracks.push(new THREE.VectorKeyframeTrack(`${bones[j].uuid}.position`, times, moved));
  }
  const animation = new THREE.AnimationClip(clipName, (F - 1) * frameTime, tracks);
  const scene = new THREE.Scene();
  scene.add(armature);
  return { scene, animation };
}

/**
 * Joint j's rotations as glTF stores them (x, y, z, w), each on the side of the previous one:
 * q and -q are one rotation, but a sampler blending between them would turn the long way round.
 */
function quaternions(rotations, F, J, j) {
  const out = new Float32Array(F * 4);
  let px = 0, py = 0, pz = 0, pw = 1;
  for (let f = 0; f < F; ++f) {
    const i = (f * J + j) * 4;
    let w = rotations[i], x = rotations[i + 1], y = rotations[i + 2], z = rotations[i + 3];
    if (w * pw + x * px + y * py + z * pz < 0) w = -w, x = -x, y = -y, z = -z;
    out.set([x, y, z, w], f * 4);
    px = x, py = y, pz = z, pw = w;
  }
  return out;
}

/** Joint j's positions in metres, or null when every frame holds it at its rest offset. */
function translations(positions, offsets, F, J, j, scale) {
  let moves = false;
  for (let f = 0; f < F && !moves; ++f)
    for (let k = 0; k < 3; ++k) if (positions[(f * J + j) * 3 + k] !== offsets[j * 3 + k]) moves = true;
  if (!moves) return null;
  const out = new Float32Array(F * 3);
  for (let f = 0; f < F; ++f) for (let k = 0; k < 3; ++k) out[f * 3 + k] = positions[(f * J + j) * 3 + k] * scale;
  return out;
}

/**
 * The mesh the skin binds: a thin double pyramid along each bone of the body, rigid on the
 * bone's parent, so that a viewer shows the motion. Bones above the hips (Bandai Namco's
 * joint_Root, a static node at the world's origin) are not part of the body and get none.
 */
function standIn(THREE, motion, scale) {
  const { parents, offsets, hip } = motion;
  const J = parents.length;
  const body = Array.from(parents, (p, j) => hip < 0 || j === hip);
  const rest = new Float64Array(J * 3);
  for (let j = 0; j < J; ++j) {
    const p = parents[j];
    if (p >= 0 && body[p]) body[j] = true;
    for (let k = 0; k < 3; ++k) rest[j * 3 + k] = (p >= 0 ? rest[p * 3 + k] : 0) + offsets[j * 3 + k] * scale;
  }
  const vertices = [], joints = [];
  const a = new THREE.Vector3(), b = new THREE.Vector3(), axis = new THREE.Vector3();
  const u = new THREE.Vector3(), v = new THREE.Vector3(), ring = [0, 1, 2, 3].map(() => new THREE.Vector3());
  for (let j = 0; j < J; ++j) {
    const p = parents[j];
    if (p < 0 || !body[p]) continue;
    a.fromArray(rest, p * 3);
    b.fromArray(rest, j * 3);
    const length = axis.subVectors(b, a).length();
    if (length < 1e-9) continue;
    axis.divideScalar(length);
    u.set(1, 0, 0);
    if (Math.abs(axis.x) > 0.9) u.set(0, 1, 0);
    u.cross(axis).normalize();
    v.crossVectors(axis, u);
    const r = 0.08 * length, waist = a.clone().addScaledVector(axis, 0.2 * length);
    ring.forEach((c, i) => c.copy(waist).addScaledVector(i % 2 ? v : u, i < 2 ? r : -r));
    const [c0, c1, c2, c3] = [ring[0], ring[1], ring[2], ring[3]];
    for (const [x, y] of [[c0, c1], [c1, c2], [c2, c3], [c3, c0]]) {
      vertices.push(...a.toArray(), ...y.toArray(), ...x.toArray(), ...b.toArray(), ...x.toArray(), ...y.toArray());
      for (let n = 0; n < 6; ++n) joints.push(p);
    }
  }
  const geometry = new THREE.BufferGeometry();
  geometry.setAttribute('position', new THREE.Float32BufferAttribute(vertices, 3));
  geometry.setAttribute('skinIndex', new THREE.Uint16BufferAttribute(joints.flatMap((j) => [j, 0, 0, 0]), 4));
  geometry.setAttribute('skinWeight', new THREE.Float32BufferAttribute(joints.flatMap(() => [1, 0, 0, 0]), 4));
  geometry.computeVertexNormals();
  return geometry;
}

/**
 * GLTFExporter reads its Blobs with FileReader, a browser API that Node (18+, which has Blob)
 * lacks: under Node the part of it the exporter uses is installed once, on Blob.arrayBuffer().
 */
function provideFileReader() {
  if (typeof globalThis.FileReader !== 'undefined') return;
  globalThis.FileReader = class FileReader {
    readAsArrayBuffer(blob) {
      blob.arrayBuffer().then((bytes) => {
        this.result = bytes;
        this.onloadend?.();
      });
    }
  };
}
