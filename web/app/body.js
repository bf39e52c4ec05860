// A figure you can read, built from the skeleton alone (no character asset, any rig): a shaded,
// tapered limb along each bone, a ball at each joint and a smooth column for the torso, sized
// from the bone lengths and the figure's height, its left side light and its right side dark
// (its palette), casting shadows. Limbs, torso and balls are three instanced meshes whose
// matrices are rewritten for each frame shown; nothing is rebuilt while playing.
import * as THREE from 'three';

// Limb thickness: a radius of this fraction of the bone's length, by the body part the bone
// leaves from (the core's mapping: 'left thigh' is the joint at the hip, so the bone from it is
// the thigh). A fraction keeps short bones (fingers, toes) slim instead of balls; the cap below
// keeps long ones (a mis-scaled or stretched bone) from swelling.
const THICKNESS = { thigh: 0.16, shin: 0.12, foot: 0.16, 'upper arm': 0.14, forearm: 0.12, hand: 0.2, clavicle: 0.12, neck: 0.3 };
const GENERIC_THICKNESS = 0.14;
/** Fractions of the figure's height: the thickest limb, the torso's radius, the head's. */
const MAX_RADIUS = 0.045, TORSO_RADIUS = 0.085, HEAD_RADIUS = 0.065;
/** A limb narrows to this fraction of its radius toward the child joint (a thigh toward the knee). */
const TAPER = 0.7;

/**
 * A limb of unit length along +Y (the parent joint at y = 0, the child's at y = 1) and unit
 * largest radius: rounded at both ends, narrowing toward the child.
 */
function limbGeometry() {
  const points = [];
  const steps = 9;
  let widest = 0;
  for (let i = 0; i <= steps; ++i) {
    const t = i / steps;
    const r = Math.sqrt(Math.max(0, 1 - Math.abs(2 * t - 1) ** 3)) * (1 - (1 - TAPER) * t);
    widest = Math.max(widest, r);
    points.push(new THREE.Vector2(r, t));
  }
  for (const p of points) p.x /= widest;
  return new THREE.LatheGeometry(points, 10);
}

/** A segment of the torso: an open tube of unit radius along +Y from 0 to 1; the balls of its joints close it. */
function tubeGeometry() {
  return new THREE.CylinderGeometry(1, 1, 1, 12, 1, true).translate(0, 0.5, 0);
}

/**
 * Which side each joint is on ('left', 'right' or 'middle'): that of its nearest ancestor (or
 * itself) the core's mapping names as a left or right part; 'middle' without a mapping.
 */
function sidesOf(parents, parts) {
  const side = new Array(parents.length).fill(null);
  for (const { part, index } of parts ?? []) {
    if (part.startsWith('left ')) side[index] = 'left';
    else if (part.startsWith('right ')) side[index] = 'right';
  }
  return parents.map((p, j) => {
    let k = j;
    while (k >= 0 && !side[k]) k = parents[k];
    return k >= 0 ? side[k] : 'middle';
  });
}

/**
 * The sizes, in the clip's units, from the first frame's bone lengths: { radius: of each
 * joint's bone (from its parent), torso: 1 where that bone is the torso's (as wide as the torso
 * whatever its length), tube: 1 where it is inside the torso (hips and spine joints at both
 * ends), ball: of each joint, head: the head joint or -1 }. drawn: the joints of the body;
 * parts: the core's mapping's, or null (every bone a limb).
 */
function sizes(parents, positions, height, parts, drawn) {
  const J = parents.length;
  const part = new Array(J).fill('');
  for (const p of parts ?? []) part[p.index] = p.part.replace(/^(left|right) /, '');
  const core = (j) => part[j] === 'hips' || part[j].startsWith('spine');
  const length = (j) => Math.hypot(...[0, 1, 2].map((k) => positions[j * 3 + k] - positions[parents[j] * 3 + k]));
  const radius = new Float64Array(J), ball = new Float64Array(J), tube = new Uint8Array(J), torso = new Uint8Array(J);
  const children = Array.from({ length: J }, () => []);
  for (let j = 0; j < J; ++j) {
    const p = parents[j];
    if (p < 0 || !drawn[p]) continue;
    children[p].push(j);
    if (core(p) && (core(j) || part[j] === 'neck')) {
      torso[j] = 1;
      tube[j] = core(j) ? 1 : 0;  // the chest's bone to the neck rounds the torso off: a limb's shape
      radius[j] = TORSO_RADIUS * height;
    } else {
      radius[j] = Math.min((THICKNESS[part[p]] ?? GENERIC_THICKNESS) * length(j), MAX_RADIUS * height);
    }
  }
  let head = -1;
  for (let j = 0; j < J; ++j) {
    if (!drawn[j]) continue;
    if (part[j] === 'head') head = j;
    // A ball fills the joint where limbs meet (a knee, an elbow), no wider than they are; the
    // torso's are as wide as the torso, closing its tube.
    if (core(j)) ball[j] = TORSO_RADIUS * height;
    else ball[j] = 0.8 * Math.max(radius[j] * TAPER, ...children[j].map((c) => radius[c]));
  }
  if (head >= 0) ball[head] = HEAD_RADIUS * height;
  return { radius, torso, tube, ball, head };
}

function instanced(scene, geometry, material, count) {
  const mesh = new THREE.InstancedMesh(geometry, material, Math.max(1, count));
  mesh.count = count;
  mesh.instanceMatrix.setUsage(THREE.DynamicDrawUsage);
  mesh.frustumCulled = false;
  mesh.castShadow = true;
  scene.add(mesh);
  return mesh;
}

export class Body {
  /**
   * parents: the skeleton's; positions: world positions whose first frame gives the bone
   * lengths; height: the figure's; parts: the core's mapping (clip.mapping.parts: { part,
   * index }), or null; material: the figure's (shared, kept by the viewer; its colour stays
   * white: the palette is the instances' colours). Joints above the hips (hip; Bandai Namco's
   * joint_Root, a static node at the world's origin) are not part of the body: only the hips
   * and what hangs below them are drawn.
   */
  constructor(scene, { parents, positions, height, parts = null, hip = -1, material }) {
    this.parents = parents;
    const J = parents.length;
    const body = parents.map((p, j) => hip < 0 || j === hip);
    for (let j = 0; j < J; ++j) if (parents[j] >= 0 && body[parents[j]]) body[j] = true;
    this.shown = [];   // joints drawn (a ball each)
    this.bones = [];   // joints whose bone from the parent is drawn
    for (let j = 0; j < J; ++j) {
      if (!body[j]) continue;
      this.shown.push(j);
      if (parents[j] >= 0 && body[parents[j]]) this.bones.push(j);
    }
    Object.assign(this, sizes(parents, positions, height, parts, body));
    this.limbBones = this.bones.filter((j) => !this.tube[j]);
    this.tubeBones = this.bones.filter((j) => this.tube[j]);
    this.limbs = instanced(scene, limbGeometry(), material, this.limbBones.length);
    this.tubes = instanced(scene, tubeGeometry(), material, this.tubeBones.length);
    this.joints = instanced(scene, new THREE.SphereGeometry(1, 12, 8), material, this.shown.length);
    this.meshes = [this.limbs, this.tubes, this.joints];
    this.sides = sidesOf(parents, parts);
    this.palette = null;
    this.material = material;
    this.offset = new THREE.Vector3();
    this.positions = null;
  }

  /**
   * Colours the figure: palette { left, middle, right } (sRGB hex), each joint and the bone to
   * it by its side. Written only when the palette changes (a key frame to a generated one).
   */
  setPalette(palette) {
    if (palette === this.palette) return;
    this.palette = palette;
    const colour = new THREE.Color();
    const paint = (mesh, joints) => {
      joints.forEach((j, i) => mesh.setColorAt(i, colour.setHex(palette[this.sides[j]])));
      if (mesh.instanceColor) mesh.instanceColor.needsUpdate = true;
    };
    paint(this.limbs, this.limbBones);
    paint(this.tubes, this.tubeBones);
    paint(this.joints, this.shown);
  }

  set visible(v) {
    for (const mesh of this.meshes) mesh.visible = v;
  }

  set castShadow(v) {
    for (const mesh of this.meshes) mesh.castShadow = v;
  }

  /** Poses the figure at frame f of its positions (Float32Array F·J·3). */
  show(f) {
    const P = this.positions;
    if (!P) return;
    const J = this.parents.length, base = f * J * 3;
    const m = new THREE.Matrix4(), a = new THREE.Vector3(), b = new THREE.Vector3(), d = new THREE.Vector3();
    const q = new THREE.Quaternion(), s = new THREE.Vector3(), up = new THREE.Vector3(0, 1, 0);
    const at = (j, v) => v.set(P[base + j * 3], P[base + j * 3 + 1], P[base + j * 3 + 2]).add(this.offset);
    // Each bone from its parent joint to its joint, as long as it is in this frame (position
    // channels may stretch it).
    const place = (mesh) => (j, i) => {
      at(this.parents[j], a);
      d.subVectors(at(j, b), a);
      const length = d.length(), r = this.radius[j];
      q.setFromUnitVectors(up, length > 1e-9 ? d.divideScalar(length) : up);
      mesh.setMatrixAt(i, m.compose(a, q, s.set(r, Math.max(length, 1e-6), r)));
    };
    this.limbBones.forEach(place(this.limbs));
    this.tubeBones.forEach(place(this.tubes));
    this.shown.forEach((j, i) => {
      at(j, a);
      const r = this.ball[j];
      // The head's ball sits above its joint (the neck's top), along the neck.
      if (j === this.head && this.parents[j] >= 0) a.addScaledVector(d.subVectors(a, at(this.parents[j], b)).normalize(), 0.6 * r);
      this.joints.setMatrixAt(i, m.compose(a, q.identity(), s.setScalar(Math.max(r, 1e-6))));
    });
    for (const mesh of this.meshes) mesh.instanceMatrix.needsUpdate = true;
  }

  /** The world position of joint j at frame f, offset included. */
  joint(f, j, v = new THREE.Vector3()) {
    const P = this.positions, i = (f * this.parents.length + j) * 3;
    return v.set(P[i], P[i + 1], P[i + 2]).add(this.offset);
  }

  /** Frees the geometry; the material is the viewer's (kept: freeing it would free its compiled shaders too). */
  dispose(scene) {
    for (const mesh of this.meshes) {
      scene.remove(mesh);
      mesh.geometry.dispose();
      mesh.dispose();
    }
  }
}
