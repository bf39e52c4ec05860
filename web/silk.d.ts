// TypeScript declarations of web/silk.js (and web/node.js, its Node entry), the npm package's
// API. The ONNX Runtime backend is declared in ort.d.ts ('silk-web/ort').
//
// Poses are typed arrays, frame-major (element f · joints + j): rotations as quaternions
// (w, x, y, z), 4 numbers each; positions in the file's units (centimetres for Bandai Namco and
// LaFAN1), 3 numbers each; Y up.

export type Method = 'silk' | 'interp' | 'zero';
export type Bytes = Uint8Array | ArrayBuffer;

/** A backend that runs the network outside the core, such as ortBackend of 'silk-web/ort'. */
export interface NetworkBackend {
  /** What silk.backend reads: 'ort' for ortBackend. */
  readonly name: string;
  createNetwork(onnxBytes: Uint8Array, options: { wasmPaths?: string | Record<string, string> }): Promise<{
    run(tokens: Float32Array, count: number): Promise<Float32Array>;
    dispose(): unknown;
  }>;
}

export interface CreateSilkOptions {
  /** The model's .safetensors; null: no model (only the interp and zero methods). */
  modelBytes?: Bytes | null;
  /** Where to load the model from (default: the shipped model, defaultModelUrl). */
  modelUrl?: string | URL;
  /** The model's name in error messages (default: its file name). */
  modelName?: string;
  /**
   * 'wasm' (default): the core's own engine. ortBackend (import { ortBackend } from
   * 'silk-web/ort'): ONNX Runtime Web runs the network.
   */
  backend?: 'wasm' | NetworkBackend;
  /** For 'ort': the same model as .onnx (default: modelUrl with .onnx for .safetensors). */
  onnxBytes?: Bytes;
  onnxUrl?: string | URL;
  /** For 'ort': where ONNX Runtime Web's own .wasm files are served (ort.env.wasm.wasmPaths). */
  ortWasmPaths?: string | Record<string, string>;
  /**
   * The longest gap SILK fills, in model frames at 30 fps: a whole number from 1 to
   * MAX_GAP_LIMIT (900, 30 s); default the core's, 120 (4 s). silk.limitsFor(clip) gives it in a clip's frames.
   */
  maxGap?: number;
  /** The core's .wasm, when it is not beside silk.js (a module of its own is made). */
  wasmBinary?: Bytes;
  wasmUrl?: string | URL;
}

export interface Skeleton {
  /** Joints in file order: a parent always comes before its children. */
  readonly names: string[];
  /** Index of each joint's parent, -1 for the root. */
  readonly parents: Int32Array;
  /** Each joint's OFFSET (J·3). */
  readonly offsets: Float64Array;
  /** Each joint's BVH channels in file order, e.g. "Xposition Yposition Zposition Zrotation Yrotation Xrotation". */
  readonly channels: string[];
}

export interface SkeletonProfile {
  /** "lafan1", "bandai-namco", ...; "heuristic" when guessed; "none" when not even the hips were found. */
  readonly name: string;
  /** True for a built-in profile (a model may be trained on the skeleton as it is). SILK runs on other humanoids through clip.mapping. */
  readonly known: boolean;
  /** Index of the hip joint (-1 for "none"). */
  readonly hip: number;
  /** The hip's local forward axis. */
  readonly forward: Float64Array;
  /** Why no trained model fits, for a profile that is not known. */
  readonly message: string;
}

/** One body part the model knows and the clip's joint that plays it. */
export interface MappedPart {
  /** "hips", "spine 1" ... "spine 4", "neck", "head", "left clavicle", "left upper arm", "left forearm", "left hand", "left thigh", "left shin", "left foot", "left toe", and the same on the right. */
  readonly part: string;
  /** The joint's name. */
  readonly joint: string;
  /** The joint's index in clip.skeleton. */
  readonly index: number;
  /** One line: how it was found ("first of the leg's two longest bones; ..."), or "given by mapping". */
  readonly reason: string;
}

/** How a skeleton's joints play the body parts the model knows (see docs/retargeting.md). */
export interface BodyMapping {
  /** Every mapped part: hips, the spine chain (1 to 4 joints), neck, head, each side's limbs (clavicle and toe where there are). */
  readonly parts: readonly MappedPart[];
  /** Part name -> joint name, e.g. joints['left thigh'] === 'LeftUpLeg'. */
  readonly joints: Readonly<Record<string, string>>;
  /** The world's up axis in the clip: '+Y', '-Z', ... */
  readonly up: string;
  readonly upVector: readonly [number, number, number];
  /** The hips' local axis that points where the body faces, measured from the motion. */
  readonly forward: readonly [number, number, number];
  /** The mapping as JSON text, in the form setMapping and options.mapping read. */
  readonly json: string;
  /** Where a given mapping came from (setMapping's source); '' for the one found. */
  readonly givenBy: string;
}

/**
 * A mapping given by hand: joint names of the clip. clavicle, toe and up are optional; the
 * body's forward is measured from the motion.
 */
export interface MappingSpec {
  hips: string;
  /** From the hips up, 1 to 4 joints; the last is the chest the neck and arms hang from. */
  spine: string[];
  neck: string;
  head: string;
  left: LimbSpec;
  right: LimbSpec;
  up?: 'x' | 'y' | 'z' | '-x' | '-y' | '-z';
}

export interface LimbSpec {
  clavicle?: string | null;
  upper_arm: string;
  forearm: string;
  hand: string;
  thigh: string;
  shin: string;
  foot: string;
  toe?: string | null;
}

/** SILK's limits: in model frames (silk.limits) or in a clip's frames (silk.limitsFor(clip)). */
export interface Limits {
  /** Frames per second of the frames below (30 for the model's). */
  readonly fps: number;
  /** The frames SILK reads before a gap's first key: 10 model frames, round(10 × fps / 30) of a clip's. */
  readonly context: number;
  readonly contextSeconds: number;
  /** The longest gap SILK fills (silk.maxGap model frames, 4 s by default). */
  readonly maxGap: number;
  readonly maxGapSeconds: number;
}

export interface ClipLimits extends Limits {
  /** The clip's seconds per frame. */
  readonly frameTime: number;
}

export interface Poses {
  rotations: Float64Array;
  positions: Float64Array;
}

/** [x, y, z]: an array or a typed array of 3 numbers. */
export type Vector3 = ArrayLike<number>;

export type LimbEnd = 'left hand' | 'right hand' | 'left foot' | 'right foot';

export interface MoveOptions {
  /** A point of the vertical line the frames turn about (default [0, 0, 0]). */
  pivot?: Vector3;
  /** Radians, counter-clockwise seen from above (default 0). */
  yaw?: number;
  /** Added after the turn; its vertical part is ignored (default [0, 0, 0]). */
  shift?: Vector3;
}

export interface JoinOptions {
  /** Frames to in-between between the clips, in the first clip's frames (default 30). */
  transition?: number;
}

export interface JoinedClips {
  /** a, the transition (interpolated until in-betweened), then b aligned; the caller owns it (dispose()). */
  clip: Clip;
  /** Every frame of a and of b: inbetween(clip, keys) fills the transition. */
  keys: Int32Array;
  /** The transition's first frame: a.frames. */
  transitionStart: number;
  transitionFrames: number;
}

export class Clip {
  private constructor();
  readonly name: string;
  readonly frames: number;
  /** Seconds per frame. */
  readonly frameTime: number;
  /** Seconds. */
  readonly duration: number;
  readonly skeleton: Skeleton;
  readonly profile: SkeletonProfile;
  /**
   * The skeleton as the body parts SILK knows, found from its hierarchy, bone lengths and
   * motion or given by setMapping (frozen). Null for a skeleton that is not a humanoid:
   * SILK cannot run on it (interpolation and zero velocity can), mappingError says why.
   */
  readonly mapping: BodyMapping | null;
  /** Why there is no mapping ("no legs: ..."); '' when there is one. */
  readonly mappingError: string;
  /**
   * Maps the skeleton as given (JSON text or an object); null: back to the mapping found.
   * Throws an Error naming `source` (default 'mapping') and the field, e.g.
   * `mapping: "left.thigh" names 'Thigh', which is not a joint of the clip`. Clips
   * in-betweened from this one keep it.
   */
  setMapping(mapping: string | MappingSpec | null, source?: string): void;
  /** F·J·4: each joint's rotation relative to its parent. */
  localRotations(): Float64Array;
  /** F·J·3: each joint's position in its parent's frame (its OFFSET without position channels). */
  localPositions(): Float64Array;
  /** Forward kinematics: every joint's rotation (F·J·4) and position (F·J·3) in the world. */
  globalPoses(): Poses;
  /** F·J·3: every joint's world position, for display. */
  globalPositions(): Float64Array;
  /**
   * Replaces every frame's local poses (positions may be left out). Rotations are normalised;
   * one more than 0.001 off unit length is refused, naming the frame, the joint and the
   * length. Throws for a value BVH cannot hold: non-finite, a joint without position
   * channels moved off its OFFSET, a joint without rotation channels rotated; and for arrays
   * of the wrong kind or length.
   */
  setLocal(rotations: ArrayLike<number>, positions?: ArrayLike<number>): void;
  /**
   * Replaces one frame's local pose: J rotations (w, x, y, z) and J positions (left out: they
   * stay), checked by the core, naming the joint. toBvh() reprints the frame.
   */
  setPose(frame: number, rotations: ArrayLike<number>, positions?: ArrayLike<number>): void;
  /**
   * Turns one joint (index or name) of `frame` by `turn` (w, x, y, z), a rotation in the world:
   * its world rotation becomes turn · its old one, what hangs below it follows, nothing else moves.
   */
  turnJoint(frame: number, joint: number | string, turn: ArrayLike<number>): void;
  /**
   * Moves frames first..last (both included) rigidly on the ground: turned by yaw radians
   * about the vertical through pivot, then shifted (its vertical part ignored). Vertical: the
   * mapping's up axis, +Y without a mapping. Only the roots change.
   */
  moveFrames(first: number, last: number, options?: MoveOptions): void;
  /** Two-bone IK: puts the hand or foot of `frame` at `target` (world); out of reach, the limb straightens toward it. */
  reach(frame: number, end: LimbEnd, target: Vector3): void;
  /**
   * BVH text; a clip parsed from text keeps every byte of it (a byte order mark included) but
   * the frames that changed. fresh: every line printed anew (same hierarchy and channels, 6 decimals).
   */
  toBvh(options?: { fresh?: boolean }): string;
  clone(): Clip;
  /**
   * Frees its wasm memory now. A clip left to the garbage collector is freed too, but the
   * collector does not see wasm memory: dispose() of clips in any loop (web/README.md, Lifetimes).
   */
  dispose(): void;
}

export interface Gap {
  /** The key before the gap. */
  startKey: number;
  /** The key after it: the gap is the frames strictly between. */
  target: number;
  length: number;
}

/**
 * IK after the network (SILK only): 'off' (the network alone), 'limbs' (each arm and leg
 * reaches toward the network's predicted positions), 'limbs+feet' (and feet held still while
 * they touch the ground, easing in and out).
 */
export type IkMode = 'off' | 'limbs' | 'limbs+feet';

export interface InbetweenOptions {
  method?: Method;
  /** Default: silk.defaultIk ('limbs+feet', as `silk inbetween`). Ignored by interp and zero. */
  ik?: IkMode;
  /**
   * SILK only: also in-between each gap mirrored left for right, and average the two (two
   * network passes). Default: silk.defaultMirror, as `silk inbetween`.
   */
  mirror?: boolean;
  /**
   * SILK only: this run's mapping of the clip's skeleton (JSON text or an object) instead of
   * clip.mapping; errors name "options.mapping" and the field.
   */
  mapping?: string | MappingSpec;
  /**
   * SILK only: leave a gap longer than SILK fills as it is (listed in result.skipped) instead
   * of refusing the keys. silk.plan says which gaps in advance.
   */
  skipLongGaps?: boolean;
}

/** A gap as silk.plan sees it. */
export interface PlannedGap extends Gap {
  /** Its length on the model's time (30 fps), the length the limit applies to. */
  readonly modelFrames: number;
  /** False: SILK cannot fill it (longer than limits.maxGap); inbetween refuses it, or skips it with skipLongGaps. */
  readonly usable: boolean;
  /** Why it is not usable ("159 frames (5.3 s) is longer than 120 frames (4 s), the most SILK fills"); '' when it is. */
  readonly reason: string;
  /** SILK only: context frames that fall before frame 0 (frame 0 stands in for them). */
  readonly contextBeforeClip: number;
  /** SILK only: context frames that lie in gaps left as they are, read as the clip's own. */
  readonly contextNotKeys: Int32Array;
}

export interface Plan {
  /** SILK's limits in the clip's frames. */
  readonly limits: ClipLimits;
  readonly gaps: PlannedGap[];
  /** The frames the usable gaps hold. */
  readonly filled: number;
  /** How many gaps are not usable. */
  readonly unusable: number;
}

/** Whether SILK runs on a clip, and how (silk.fit). */
export interface Fit {
  readonly runs: boolean;
  /** The model's own skeleton at 30 fps, read without retargeting. */
  readonly direct: boolean;
  /** Why SILK does not run (not a humanoid, no model); '' when it does. */
  readonly reason: string;
}

export interface InbetweenResult {
  clip: Clip;
  /** 1 at every in-betweened frame. */
  filled: Uint8Array;
  /** The gaps filled. */
  gaps: Gap[];
  /** Gaps longer than SILK fills, left as they are (options.skipLongGaps). */
  skipped: Gap[];
  /** Milliseconds, as seen from JavaScript. */
  ms: number;
  /** Milliseconds inside the core (with the 'ort' backend: the network included). */
  coreMs: number;
  /**
   * How the clip reached the model, for SILK: e.g. "retargeted onto the model's skeleton
   * (scale 0.932), resampled from 120 fps to 30"; '' for the model's own skeleton at 30 fps
   * (and for interp and zero).
   */
  retargeting: string;
}

export interface ModelInfo {
  readonly source: string;
  readonly preset: string;
  readonly profile: string;
  readonly joints: number;
  readonly context: number;
  readonly velocityMode: 'causal' | 'paper';
  /** What the network outputs for a missing frame: its features, or their difference to the gap's linear blend. */
  readonly outputMode: 'absolute' | 'interpolation-residual';
  readonly layers: number;
  readonly heads: number;
  readonly dModel: number;
  readonly dFF: number;
  readonly dIn: number;
  readonly dOut: number;
  /** The model file's free-form record of its training. */
  readonly training: Record<string, unknown>;
}

/** The LaFAN1 benchmark metrics on global poses of S windows × L frames (window-major). */
export interface Metrics {
  /** Mean over frames of the L2 distance of the global quaternions (F·J·4 each). */
  l2q(truth: ArrayLike<number>, prediction: ArrayLike<number>, joints: number): number;
  /** Mean over frames of ‖(p̂ − p) ⊘ σ‖ of the global positions (F·J·3 each), σ one std per joint coordinate (J·3). */
  l2p(truth: ArrayLike<number>, prediction: ArrayLike<number>, joints: number, std: ArrayLike<number>): number;
  /** NPSS of the global quaternions (F·J·4 each) in windows of windowLength frames. */
  npss(truth: ArrayLike<number>, prediction: ArrayLike<number>, joints: number, windowLength: number): number;
}

export class Silk {
  private constructor();
  /** 'wasm', or the name of the backend given ('ort'). */
  readonly backend: string;
  /** The longest gap SILK fills, in model frames at 30 fps (createSilk's maxGap); longer gaps are refused. */
  readonly maxGap: number;
  /** The loaded model, or null. */
  readonly model: ModelInfo | null;
  /** SILK's context and longest gap in model frames (30 fps) and seconds (frozen). */
  readonly limits: Limits;
  /** The same in the frames of a clip (or of a frame time in seconds), from the core: context (1/3 s) and the longest gap it accepts. */
  limitsFor(clip: Clip | number): ClipLimits;
  /** True when SILK runs on the clip without retargeting: the model's own skeleton at 30 fps. */
  fitsDirectly(clip: Clip): boolean;
  /** Whether SILK runs on the clip, decided as a run decides it (the retargeting is measured now and kept). */
  fit(clip: Clip): Fit;
  /** What inbetween(clip, keys, options) will do: its gaps, which are usable and why not, and what their context reads. */
  plan(clip: Clip, keys: ArrayLike<number> | string, options?: InbetweenOptions): Plan;
  readonly metrics: Metrics;
  /** Every IK setting options.ik takes, in order: ['off', 'limbs', 'limbs+feet'] (frozen). */
  readonly ikModes: readonly IkMode[];
  /** The IK setting used when options.ik is not given: 'limbs+feet'. */
  readonly defaultIk: IkMode;
  /** Whether SILK averages each gap with its mirror's when options.mirror is not given. */
  readonly defaultMirror: boolean;
  /** Parses BVH text; throws an Error with the reader's message ("name:line: expected ..."). */
  parseBvh(text: string, name?: string): Clip;
  /** Keys such as "0-9,40,80" as frame numbers; throws naming the bad item. */
  parseKeys(text: string, frames: number): Int32Array;
  /**
   * Fills every gap between consecutive keys (increasing frame numbers, or text such as
   * "0-9,40,80"; an array is read exactly as the same keys as text). `clip` must come from
   * this Silk object's wasm module; `options` is an object or left out.
   */
  inbetween(clip: Clip, keys: ArrayLike<number> | string, options?: InbetweenOptions): Promise<InbetweenResult>;
  /** inbetween() without a promise: the wasm backend, or interp and zero on either. */
  inbetweenSync(clip: Clip, keys: ArrayLike<number> | string, options?: InbetweenOptions): InbetweenResult;
  /**
   * Two takes as one clip: a, a transition gap, then b resampled to a's rate, turned and
   * moved on the ground to start where and facing as a ends; b of another skeleton is
   * retargeted onto a's through the model's (refused without a model).
   */
  joinClips(a: Clip, b: Clip, options?: JoinOptions): JoinedClips;
  /**
   * Frees the model and the networks; every later call is refused. An 'ort' in-between under
   * way finishes first.
   */
  dispose(): void;
}

/** The largest maxGap createSilk accepts, in model frames (900: 30 s). */
export const MAX_GAP_LIMIT: number;

/** Where the shipped model lies in the package. */
export const defaultModelUrl: URL;

export function createSilk(options?: CreateSilkOptions): Promise<Silk>;
