// A motion clip held by the wasm core. Poses leave and enter it as typed arrays, frame-major
// (element f · joints + j): rotations as quaternions (w, x, y, z), positions in the file's
// units (Bandai Namco and LaFAN1: centimetres), Y up.

import { check, describe, own, release } from './core.js';

// Emscripten's own decoder drops a leading byte order mark; toBvh() keeps the source's.
const utf8 = new TextDecoder('utf-8', { ignoreBOM: true });

export class Clip {
  #core;
  #handle;
  #skeleton = null;
  #profile = null;
  #body = null;

  /** @internal Clips come from Silk.parseBvh() and Silk.inbetween(). */
  constructor(core, handle) {
    this.#core = core;
    this.#handle = own(this, handle);
  }

  /** @internal The wasm handle, for the calls that take a clip. */
  get handle() {
    if (this.#handle === null) throw new Error('this clip has been disposed');
    return this.#handle;
  }

  /**
   * @internal The handle of `clip` for a call into `core`: refused, naming what was passed,
   * when it is not a Clip, or is one of another wasm module (its handle means nothing here).
   */
  static handleOf(clip, core) {
    if (!(clip instanceof Clip)) throw new TypeError(`expected a Clip (from silk.parseBvh or silk.inbetween), got ${describe(clip)}`);
    if (clip.#core !== core)
      throw new Error(`the clip '${clip.name}' belongs to another wasm module (a createSilk() with its own wasmBinary or wasmUrl): ` +
        "parse its toBvh() with this Silk object's parseBvh");
    return clip.handle;
  }

  /** The name it was parsed under (error messages use it). */
  get name() { return this.handle.name(); }
  get frames() { return this.handle.frameCount(); }
  /** Seconds per frame. */
  get frameTime() { return this.handle.frameTime(); }
  get duration() { return this.frames * this.frameTime; }

  /**
   * Joints in file order (a parent before its children): names, parents (-1 for the root),
   * offsets (J·3) and each joint's BVH channels ("Xposition Yposition Zposition Zrotation ...").
   */
  get skeleton() {
    if (!this.#skeleton) {
      const h = this.handle;
      this.#skeleton = Object.freeze({ names: h.names(), parents: h.parents(), offsets: h.offsets(), channels: h.channels() });
    }
    return this.#skeleton;
  }

  /**
   * The skeleton profile it matched: { name, known, hip, forward, message }. known is false
   * for a skeleton no model was trained on (name "heuristic", or "none" when not even the hips
   * were found; SILK reaches it through `mapping`); message says how it was guessed.
   */
  get profile() {
    if (!this.#profile) this.#profile = Object.freeze(this.handle.profile());
    return this.#profile;
  }

  /**
   * The skeleton as the body parts SILK knows, found from its hierarchy, bone lengths and
   * motion (or given by setMapping): { parts: [{ part, joint, index, reason }], joints:
   * { part: joint name }, up ('+Y', ...), upVector, forward (the hips' local axis the body
   * faces), json (the mapping as setMapping reads it), givenBy ('' when found) }. Null for a
   * skeleton that is not a humanoid: mappingError says why, and only interpolation and zero
   * velocity work on it. Frozen.
   */
  get mapping() { return this.#mapped().mapping; }

  /** Why the skeleton has no mapping ("no legs: ..."); '' when it has one. */
  get mappingError() { return this.#mapped().error; }

  /**
   * Maps the skeleton as given: JSON text or an object such as { hips: 'Hips', spine: [...],
   * neck, head, left: { clavicle?, upper_arm, forearm, hand, thigh, shin, foot, toe? },
   * right: {...}, up?: 'y' } (clip.mapping.json is one). null goes back to the mapping found.
   * Throws an Error naming `source` and the field (mapping: "left.thigh" names 'Thigh', which
   * is not a joint of the clip). Clips in-betweened from this one keep it.
   */
  setMapping(mapping, source = 'mapping') {
    check(this.#core, this.handle.setMapping(mappingText(mapping), source));
    this.#body = null;
  }

  #mapped() {
    if (!this.#body) {
      const { mapping, error } = check(this.#core, this.handle.body());
      if (mapping) {
        mapping.upVector = Array.from(mapping.upVector);
        mapping.forward = Array.from(mapping.forward);
      }
      this.#body = { mapping: mapping && deepFreeze(mapping), error };
    }
    return this.#body;
  }

  /** Float64Array(F·J·4): each joint's rotation relative to its parent. */
  localRotations() { return check(this.#core, this.handle.localRotations()); }
  /** Float64Array(F·J·3): each joint's position in its parent's frame (its OFFSET where it has no position channels). */
  localPositions() { return check(this.#core, this.handle.localPositions()); }

  /** Forward kinematics: { rotations: Float64Array(F·J·4), positions: Float64Array(F·J·3) } in the world. */
  globalPoses() { return check(this.#core, this.handle.globalPoses()); }
  /** Float64Array(F·J·3): every joint's world position, for display. */
  globalPositions() { return this.globalPoses().positions; }

  /**
   * Replaces the local poses of every frame (the layouts of localRotations() and
   * localPositions(); positions may be left out). Rotations are normalised: one more than
   * 1e-3 off unit length is refused. Throws when a value cannot be written to BVH: a
   * non-finite number, a joint without position channels moved away from its OFFSET, or a
   * joint without rotation channels rotated.
   */
  setLocal(rotations, positions) {
    const h = this.handle, poses = h.frameCount() * h.jointCount();
    // Checked here, before the bindings copy them: a wrong argument gets a message, not embind's.
    checkNumbers(rotations, 4 * poses, `${h.name()}: local rotations`);
    if (positions !== undefined && positions !== null) checkNumbers(positions, 3 * poses, `${h.name()}: local positions`);
    check(this.#core, h.setLocal(rotations, positions));
  }

  /**
   * Replaces one frame's local pose: J rotations (w, x, y, z) and J positions, the layouts of
   * localRotations() and localPositions() for one frame (positions left out: they stay). The
   * core's checks, naming the joint: a rotation more than 1e-3 off unit length, a non-finite
   * value, a joint without position channels moved from its OFFSET, or one without rotation
   * channels rotated. Rotations are normalised. toBvh() reprints the frame.
   */
  setPose(frame, rotations, positions) {
    const h = this.handle, joints = h.jointCount();
    checkFrame(frame, `${h.name()}: setPose's frame`);
    checkNumbers(rotations, 4 * joints, `${h.name()}: setPose's rotations`);
    if (positions !== undefined && positions !== null) checkNumbers(positions, 3 * joints, `${h.name()}: setPose's positions`);
    check(this.#core, h.setPose(frame, rotations, positions));
  }

  /**
   * Turns one joint of `frame` by `turn` (w, x, y, z), a rotation in the world such as a
   * gizmo's: the joint's world rotation becomes turn · its old one, what hangs below it turns
   * with it, every other joint keeps its pose. `joint`: an index into skeleton.names, or a
   * name. The core refuses a turn more than 1e-3 off unit length (closer ones are normalised)
   * and a joint without rotation channels turned. toBvh() reprints the frame.
   */
  turnJoint(frame, joint, turn) {
    const name = this.handle.name();
    checkFrame(frame, `${name}: turnJoint's frame`);
    const j = typeof joint === 'string' ? this.skeleton.names.indexOf(joint) : joint;
    if (typeof joint === 'string' && j < 0) throw new Error(`${name}: turn joint: the clip has no joint named '${joint}'`);
    if (!Number.isInteger(j) || Math.abs(j) > 2 ** 31 - 1)
      throw new TypeError(`${name}: turnJoint's joint is ${describe(joint)}: expected a joint's index or name`);
    checkNumbers(turn, 4, `${name}: turnJoint's turn`);
    check(this.#core, this.handle.turnJoint(frame, j, turn));
  }

  /**
   * Moves frames first..last (both included) as one rigid motion on the ground: turned by
   * `yaw` radians (counter-clockwise seen from above) about the vertical line through `pivot`,
   * then shifted by `shift`, whose vertical part is ignored. Vertical is the mapping's up
   * axis (+Y for a clip without a mapping). Only the root joints' channels change. Defaults:
   * pivot [0, 0, 0], yaw 0, shift [0, 0, 0].
   */
  moveFrames(first, last, options = {}) {
    const name = this.handle.name();
    checkFrame(first, `${name}: moveFrames' first frame`);
    checkFrame(last, `${name}: moveFrames' last frame`);
    if (options === null || typeof options !== 'object' || Array.isArray(options))
      throw new TypeError(`${name}: moveFrames' options are an object such as { pivot: [0, 0, 0], yaw: 0.5, shift: [10, 0, 0] }, not ${describe(options)}`);
    const { pivot = [0, 0, 0], yaw = 0, shift = [0, 0, 0] } = options;
    checkVector(pivot, `${name}: moveFrames' pivot`);
    checkVector(shift, `${name}: moveFrames' shift`);
    if (typeof yaw !== 'number' || !Number.isFinite(yaw)) throw new TypeError(`${name}: moveFrames' yaw is ${describe(yaw)}: expected a finite angle in radians`);
    check(this.#core, this.handle.moveFrames(first, last, pivot, yaw, shift));
  }

  /**
   * Puts a hand or a foot ('left hand', 'right hand', 'left foot', 'right foot') of `frame` at
   * `target` (world, [x, y, z]) by the core's two-bone IK of its limb: the upper and middle
   * joints turn in the limb's usual bend plane, the hand or foot keeps its world rotation; a
   * target out of reach straightens the limb toward it. Needs the clip's mapping.
   */
  reach(frame, end, target) {
    const name = this.handle.name();
    checkFrame(frame, `${name}: reach's frame`);
    if (typeof end !== 'string') throw new TypeError(`${name}: reach's limb is ${describe(end)}: expected 'left hand', 'right hand', 'left foot' or 'right foot'`);
    checkVector(target, `${name}: reach's target`);
    check(this.#core, this.handle.reach(frame, end, target));
  }

  /**
   * BVH text. A clip parsed from text gives that text back with only the frames that changed
   * (in-betweened, or set by setLocal, setPose, turnJoint, moveFrames or reach) reprinted; every other byte is the original's. With
   * { fresh: true } every line is printed anew (same hierarchy and channels, 6 decimals).
   */
  toBvh({ fresh = false } = {}) { return utf8.decode(check(this.#core, this.handle.toBvh(!!fresh))); }

  clone() { return new Clip(this.#core, this.handle.copy()); }

  /**
   * Frees its wasm memory now. A clip left to the garbage collector is freed too, once
   * collected, but the collector does not see wasm memory: loops should dispose().
   */
  dispose() {
    release(this, this.#handle);
    this.#handle = null;
  }
}

/** Throws unless `values` is an array or typed array of `expected` numbers. */
function checkNumbers(values, expected, what) {
  const list = Array.isArray(values) || (ArrayBuffer.isView(values) && !(values instanceof DataView));
  if (!list) throw new TypeError(`${what}: expected ${expected} numbers (an array or a typed array), found ${describe(values)}`);
  if (values.length !== expected) throw new Error(`${what}: expected ${expected} numbers, found ${values.length}`);
}

/** Throws unless `frame` is a whole number (the core says whether the clip has it). */
function checkFrame(frame, what) {
  if (!Number.isInteger(frame) || Math.abs(frame) > 2 ** 31 - 1) throw new TypeError(`${what} is ${describe(frame)}: expected a frame number`);
}

/** Throws unless `v` is [x, y, z]: 3 finite numbers in an array or a typed array. */
function checkVector(v, what) {
  const list = Array.isArray(v) || (ArrayBuffer.isView(v) && !(v instanceof DataView));
  if (!list || v.length !== 3 || !Array.from(v).every((x) => typeof x === 'number' && Number.isFinite(x)))
    throw new TypeError(`${what} is ${describe(v)}: expected [x, y, z], 3 finite numbers`);
}

/** A mapping as the core reads it: JSON text ('' for none). */
export function mappingText(mapping) {
  if (mapping === null || mapping === undefined) return '';
  if (typeof mapping === 'string') return mapping;
  if (typeof mapping === 'object') return JSON.stringify(mapping);
  throw new Error(`a mapping is JSON text or an object, not ${typeof mapping}`);
}

function deepFreeze(value) {
  if (value && typeof value === 'object' && !ArrayBuffer.isView(value)) {
    for (const v of Object.values(value)) deepFreeze(v);
    Object.freeze(value);
  }
  return value;
}
