// TypeScript declarations of web/silk.js, the npm package's API.
//
// Poses are typed arrays, frame-major (element f · joints + j): rotations as quaternions
// (w, x, y, z), 4 numbers each; positions in the file's units (centimetres for Bandai Namco and
// LaFAN1), 3 numbers each; Y up.

export type Method = 'silk' | 'interp' | 'zero';
export type Backend = 'wasm' | 'ort';
export type Bytes = Uint8Array | ArrayBuffer;

export interface CreateSilkOptions {
  /** The model's .safetensors; null: no model (only the interp and zero methods). */
  modelBytes?: Bytes | null;
  /** Where to load the model from (default: the shipped model, defaultModelUrl). */
  modelUrl?: string | URL;
  /** The model's name in error messages (default: its file name). */
  modelName?: string;
  /** 'wasm' (default): the core's own engine. 'ort': ONNX Runtime Web runs the network. */
  backend?: Backend;
  /** For 'ort': the same model as .onnx (default: modelUrl with .onnx for .safetensors). */
  onnxBytes?: Bytes;
  onnxUrl?: string | URL;
  /** For 'ort': where ONNX Runtime Web's own .wasm files are served (ort.env.wasm.wasmPaths). */
  ortWasmPaths?: string | Record<string, string>;
  /** The longest gap SILK fills, in frames (default 120). */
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
  /** True for a built-in profile (a trained model may fit the skeleton). */
  readonly known: boolean;
  /** Index of the hip joint (-1 for "none"). */
  readonly hip: number;
  /** The hip's local forward axis. */
  readonly forward: Float64Array;
  /** Why no trained model fits, for a profile that is not known. */
  readonly message: string;
}

export interface Poses {
  rotations: Float64Array;
  positions: Float64Array;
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
  /** F·J·4: each joint's rotation relative to its parent. */
  localRotations(): Float64Array;
  /** F·J·3: each joint's position in its parent's frame (its OFFSET without position channels). */
  localPositions(): Float64Array;
  /** Forward kinematics: every joint's rotation (F·J·4) and position (F·J·3) in the world. */
  globalPoses(): Poses;
  /** F·J·3: every joint's world position, for display. */
  globalPositions(): Float64Array;
  /**
   * Replaces every frame's local poses (positions may be left out). Throws for a value BVH
   * cannot hold: non-finite, not a unit quaternion, a joint without position channels moved
   * off its OFFSET, a joint without rotation channels rotated.
   */
  setLocal(rotations: ArrayLike<number>, positions?: ArrayLike<number>): void;
  /**
   * BVH text; a clip parsed from text keeps every byte of it but the frames that changed.
   * fresh: every line printed anew (same hierarchy and channels, 6 decimals).
   */
  toBvh(options?: { fresh?: boolean }): string;
  clone(): Clip;
  /** Frees its wasm memory now (it is freed anyway once the clip is garbage). */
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
}

export interface InbetweenResult {
  clip: Clip;
  /** 1 at every in-betweened frame. */
  filled: Uint8Array;
  gaps: Gap[];
  /** Milliseconds, as seen from JavaScript. */
  ms: number;
  /** Milliseconds inside the core (with the 'ort' backend: the network included). */
  coreMs: number;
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
  readonly backend: Backend;
  /** The longest gap (in frames) SILK fills (createSilk's maxGap); longer gaps are refused. */
  readonly maxGap: number;
  /** The loaded model, or null. */
  readonly model: ModelInfo | null;
  readonly metrics: Metrics;
  /** Every IK setting options.ik takes, in order: ['off', 'limbs', 'limbs+feet'] (frozen). */
  readonly ikModes: readonly IkMode[];
  /** The IK setting used when options.ik is not given: 'limbs+feet'. */
  readonly defaultIk: IkMode;
  /** Parses BVH text; throws an Error with the reader's message ("name:line: expected ..."). */
  parseBvh(text: string, name?: string): Clip;
  /** Keys such as "0-9,40,80" as frame numbers; throws naming the bad item. */
  parseKeys(text: string, frames: number): Int32Array;
  /** Fills every gap between consecutive keys (increasing frame numbers, or text such as "0-9,40,80"). */
  inbetween(clip: Clip, keys: ArrayLike<number> | string, options?: InbetweenOptions): Promise<InbetweenResult>;
  /** inbetween() without a promise: the wasm backend, or interp and zero on either. */
  inbetweenSync(clip: Clip, keys: ArrayLike<number> | string, options?: InbetweenOptions): InbetweenResult;
  /** Frees the model and the networks. */
  dispose(): void;
}

/** Where the shipped model lies in the package. */
export const defaultModelUrl: URL;

export function createSilk(options?: CreateSilkOptions): Promise<Silk>;
