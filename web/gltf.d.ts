// TypeScript declarations of web/gltf.js ('silk-web/gltf'): a clip as binary glTF, an import of
// its own that loads three.js (an optional peer dependency) only when toGlb() runs.
import type { Clip } from './silk.js';

/** What toGlb reads of a clip, as plain data: structured-cloneable (a Worker can post it). */
export interface Motion {
  /** The clip's name; the animation is named after it, without ".bvh". */
  name: string;
  /** Seconds per frame. */
  frameTime: number;
  /** Joints in file order: a parent before its children. */
  names: string[];
  /** Index of each joint's parent, -1 for a root. */
  parents: Int32Array;
  /** Each joint's OFFSET (J·3): the rest pose. */
  offsets: Float64Array;
  /** The hips' index (clip.profile.hip; -1: none found): joints above them get no mesh. */
  hip: number;
  /** The world's up in the clip (clip.mapping.upVector; +Y without a mapping). */
  up: [number, number, number];
  /** F·J·4: each joint's rotation relative to its parent (w, x, y, z), clip.localRotations(). */
  rotations: Float64Array;
  /** F·J·3: each joint's position in its parent's frame, clip.localPositions(). */
  positions: Float64Array;
}

/** A clip's Motion: its skeleton, up and local poses, copied out of the clip. */
export function motionOf(clip: Clip): Motion;

export interface GlbOptions {
  /** Metres per clip unit (glTF's unit is the metre); default 0.01, for clips in centimetres. */
  scale?: number;
}

/**
 * Binary glTF (.glb): one node per joint, named as in the clip, as the skin of a stand-in mesh
 * (a thin double pyramid per bone of the body), and one animation with a keyframe per frame
 * (every joint's rotation, the translation of each joint whose position moves). A clip whose up
 * is not +Y is turned so that it is. Needs the 'three' package: rejects, naming it, when it is
 * not installed; rejects a scale that is not a positive number (RangeError).
 */
export function toGlb(source: Clip | Motion, options?: GlbOptions): Promise<ArrayBuffer>;
