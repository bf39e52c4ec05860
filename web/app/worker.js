// The page's Worker: it owns the SILK core (web/silk.js, wasm) and does everything slow, so the
// page's thread only draws. It reads the files (size and binary checks before decoding),
// parses them, in-betweens, runs the forward kinematics for display and writes the BVH.
//
// Requests { id, type, ...args }; replies { id, ok: true, result } or { id, ok: false, error }.
//   init    { modelUrl? }                   -> { model, maxGap, context, limits, ikModes, defaultIk }
//   load    { file } | { url, name } | { text, name } -> the clip for display (see describe())
//   keys    { text }                        -> Int32Array: the core's reading of the keys' text
//   plan    { keys: Int32Array, method }    -> the core's plan (silk.plan), null for < 2 keys
//   inbetween { keys: Int32Array, method, ik? } -> { positions, filled, gaps, skipped, ms, coreMs, retargeting }
//   bvh     {}                              -> { name, blob }: the result (or the take) as BVH
//   motion  {}                              -> { name, motion }: the same as the package's
//                                              motionOf (silk-web/gltf), for the page's .glb
//   edit    { base, change, commit? }       -> { positions, version? }: snapshot `base` with one
//                                              edit (see applyChange) becomes the clip; commit
//                                              keeps it as a new snapshot, `version`
//   restore { version }                     -> the clip for display: snapshot `version` again (undo, redo)
//   forget  { versions }                    -> frees snapshots the page's history no longer holds
//   join    { source, transition }          -> the clip for display with keys, transitionStart and
//                                              version: the in-between shown (or the take), a
//                                              transition, then the second clip aligned (silk.joinClips)
//
// The clip is edited as snapshots: every committed edit, load and join keeps a copy of the clip
// under a version number, and an edit (each step of a drag) starts again from its base's copy.
// So a drag never adds up its steps, and undo gives back that copy itself: the same poses and
// the same frames marked as changed, hence the same BVH, byte for byte.
import { motionOf } from '../gltf.js';
import { createSilk } from '../silk.js';
import { checkSize, checkText } from './limits.js';

let silk = null, clip = null, result = null, resultMethod = null;
const snapshots = new Map();  // version -> Clip, never edited
let lastVersion = 0;
// What the snapshots of one clip may take of the wasm heap (2 GiB at most): a snapshot holds the
// clip's local poses, 7 numbers a joint a frame (the source text is shared), so a long take gets
// fewer steps of undo.
const SNAPSHOT_BYTES = 256 * 1024 * 1024, MAX_UNDO_STEPS = 200;

const handlers = {
  async init({ modelUrl }) {
    silk = await createSilk(modelUrl ? { modelUrl } : {});
    return {
      model: silk.model && { source: silk.model.source, preset: silk.model.preset, profile: silk.model.profile, joints: silk.model.joints, context: silk.model.context },
      maxGap: silk.maxGap,
      context: silk.limits.context,
      // In model frames (30 fps) and seconds; a clip's own are in its description.
      limits: silk.limits ? { ...silk.limits } : null,
      ikModes: Array.isArray(silk.ikModes) ? [...silk.ikModes] : null,
      defaultIk: typeof silk.defaultIk === 'string' ? silk.defaultIk : null,
    };
  },

  async load(source) {
    const t0 = performance.now();
    const { name, text } = await readSource(source);
    progress(`parsing ${name} (${(text.length / 1024 / 1024).toFixed(1)} MB)…`);
    const next = silk.parseBvh(text, name);  // throws "name:line: expected ..."
    const frames = next.frames;
    if (frames < 2) {
      next.dispose();
      throw new Error(`${name} has ${frames} frame${frames === 1 ? '' : 's'}: in-betweening needs at least 2`);
    }
    forgetAll();
    replaceClip(next);
    const shown = { ...describe(clip), version: keep() };
    shown.ms = performance.now() - t0;
    return transfer(shown, [shown.positions.buffer]);
  },

  async edit({ base, change, commit = false }) {
    const next = snapshot(base).clone();
    try {
      applyChange(next, change);
    } catch (e) {
      next.dispose();
      throw e;
    }
    replaceClip(next);
    const positions = Float32Array.from(clip.globalPositions());
    return transfer({ positions, version: commit ? keep() : undefined }, [positions.buffer]);
  },

  async restore({ version }) {
    replaceClip(snapshot(version).clone());
    const shown = describe(clip);
    return transfer(shown, [shown.positions.buffer]);
  },

  async forget({ versions }) {
    for (const v of versions) {
      snapshots.get(v)?.dispose();
      snapshots.delete(v);
    }
  },

  async join({ source, transition }) {
    if (!clip) throw new Error('no clip is loaded');
    const { name, text } = await readSource(source);
    progress(`parsing ${name}…`);
    const second = silk.parseBvh(text, name);
    let joined;
    try {
      // What the page shows is joined: the in-between with the edited keys, not the take's
      // frames between them.
      joined = silk.joinClips(result ?? clip, second, { transition });
    } finally {
      second.dispose();
    }
    replaceClip(joined.clip);
    const shown = { ...describe(clip), version: keep(), keys: joined.keys, transitionStart: joined.transitionStart, transitionFrames: joined.transitionFrames };
    return transfer(shown, [shown.positions.buffer]);
  },

  async keys({ text }) {
    if (!clip) throw new Error('no clip is loaded');
    return silk.parseKeys(text, clip.frames);  // throws naming the bad item
  },

  async plan({ keys, method }) {
    if (!clip) throw new Error('no clip is loaded');
    return keys.length < 2 ? null : silk.plan(clip, keys, { method });
  },

  async inbetween({ keys, method, ik }) {
    if (!clip) throw new Error('no clip is loaded');
    const t0 = performance.now();
    // A gap longer than SILK fills keeps the take's frames (the plan has said why).
    const options = method === 'silk' ? { method, skipLongGaps: true } : { method };
    // IK is a SILK setting, and only where this version of the package has it (silk.ikModes).
    if (method === 'silk' && ik && Array.isArray(silk.ikModes) && silk.ikModes.includes(ik)) options.ik = ik;
    const { clip: filledClip, filled, gaps, skipped, coreMs, retargeting = '' } = await silk.inbetween(clip, Int32Array.from(keys), options);
    const coreDone = performance.now();
    result?.dispose();
    result = filledClip;
    resultMethod = method;
    const positions = Float32Array.from(result.globalPositions());
    const flags = Uint8Array.from(filled);  // a copy of our own: transferring must never touch the core's memory
    const reply = { positions, filled: flags, gaps, skipped, coreMs, ms: coreDone - t0, totalMs: performance.now() - t0, method, retargeting };
    return transfer(reply, [positions.buffer, flags.buffer]);
  },

  async bvh() {
    if (!clip) throw new Error('no clip is loaded');
    const text = (result ?? clip).toBvh();
    return { name: downloadName('bvh'), blob: new Blob([text], { type: 'text/plain' }) };
  },

  // The .glb is written on the page's thread: three.js's exporter is loaded there (a module
  // Worker does not see the page's import map).
  async motion() {
    if (!clip) throw new Error('no clip is loaded');
    const motion = motionOf(result ?? clip);
    return transfer({ name: downloadName('glb'), motion }, [motion.rotations.buffer, motion.positions.buffer]);
  },
};

/** The download's file name: the clip's, and the method of the in-between when there is one. */
function downloadName(extension) {
  // A join is named 'a.bvh + b.bvh' by the core: 'a+b' in a file name.
  const base = clip.name.replace(/\.bvh(?= \+ |$)/gi, '').replaceAll(' + ', '+');
  return result ? `${base}-${resultMethod}.${extension}` : `${base}.${extension}`;
}

/** The clip the page edits and in-betweens becomes `next`; the last in-between was of the old one. */
function replaceClip(next) {
  clip?.dispose();
  result?.dispose();
  clip = next;
  result = null;
}

/** Keeps a copy of the clip as it is now; returns its version. */
function keep() {
  snapshots.set(++lastVersion, clip.clone());
  return lastVersion;
}

function snapshot(version) {
  const kept = snapshots.get(version);
  if (!kept) throw new Error(`no snapshot ${version} of the clip is kept`);
  return kept;
}

function forgetAll() {
  for (const kept of snapshots.values()) kept.dispose();
  snapshots.clear();
}

/**
 * One edit of `c`, by the package (the core does each):
 *   { kind: 'move', first, last, pivot, yaw, shift }  frames first..last moved rigidly on the ground
 *   { kind: 'reach', frame, end, target }             a hand or foot put on target by two-bone IK
 *   { kind: 'turn', frame, joint, turn }              a joint turned by `turn` (w, x, y, z) in the world
 */
function applyChange(c, change) {
  if (change.kind === 'move') return c.moveFrames(change.first, change.last, { pivot: change.pivot, yaw: change.yaw, shift: change.shift });
  if (change.kind === 'reach') return c.reach(change.frame, change.end, change.target);
  if (change.kind === 'turn') return c.turnJoint(change.frame, change.joint, change.turn);
  throw new Error(`unknown edit '${change.kind}'`);
}

/** The text of a file, a URL or a string, refused (with a message) before decoding if it is too big or binary. */
async function readSource({ file, url, name, text }) {
  if (typeof text === 'string') return { name: name ?? 'clip.bvh', text };
  if (url) {
    name ??= decodeURIComponent(new URL(url, self.location.href).pathname.split('/').pop());
    const response = await fetch(url);
    if (!response.ok) throw new Error(`${name}: ${response.status} ${response.statusText}`);
    file = new File([await response.blob()], name);
  }
  name = file.name || 'clip.bvh';
  checkSize(name, file.size);
  const head = new Uint8Array(await file.slice(0, 64 * 1024).arrayBuffer());
  const encoding = checkText(name, head);
  progress(`reading ${name}…`);
  const decoded = encoding === 'utf-8' ? await file.text() : new TextDecoder(encoding).decode(await file.arrayBuffer());
  return { name, text: decoded };
}

/**
 * What the page draws and says: joints, parents, world positions (Float32Array F·J·3),
 * bounds; whether SILK runs on it (any humanoid: fits), else why not (fitMessage); the
 * mapping's parts; SILK's limits in its frames; whether it is retargeted or resampled; and
 * how many steps of undo its snapshots may keep (undoSteps).
 */
function describe(c) {
  const { names, parents } = c.skeleton;
  const profile = c.profile;
  const positions = Float32Array.from(c.globalPositions());
  const J = names.length, F = c.frames;
  const min = [Infinity, Infinity, Infinity], max = [-Infinity, -Infinity, -Infinity];
  for (let i = 0; i < positions.length; i += 3)
    for (let k = 0; k < 3; ++k) {
      const v = positions[i + k];
      if (v < min[k]) min[k] = v;
      if (v > max[k]) max[k] = v;
    }
  // The height of the figure in its first frame, and the way it travels.
  let lo = Infinity, hi = -Infinity;
  for (let j = 0; j < J; ++j) {
    lo = Math.min(lo, positions[j * 3 + 1]);
    hi = Math.max(hi, positions[j * 3 + 1]);
  }
  const hip = profile.hip >= 0 ? profile.hip : 0;
  const travel = [0, 2].map((k) => positions[((F - 1) * J + hip) * 3 + k] - positions[hip * 3 + k]);
  // Whether SILK runs on it is the core's call (silk.fit): any humanoid, through the mapping.
  const mapping = c.mapping;
  const fit = silk.fit(c);
  const fits = fit.runs, fitMessage = fits ? '' : sentence(capitalise(fit.reason));
  const limits = silk.limitsFor(c);
  const direct = fit.direct;
  return {
    name: c.name, frames: F, frameTime: c.frameTime, names, parents: Int32Array.from(parents),
    profile: { name: profile.name, known: profile.known, hip: profile.hip, message: profile.message },
    fits, fitMessage, positions, bounds: { min, max, height: hi - lo > 1e-3 ? hi - lo : Math.max(1, ...max.map((v, k) => v - min[k])), travel },
    mapping: mapping && { parts: mapping.parts.map((p) => ({ ...p })), up: mapping.up, givenBy: mapping.givenBy },
    mappingError: c.mappingError,
    limits: { fps: limits.fps, context: limits.context, maxGap: limits.maxGap },
    direct,
    undoSteps: Math.max(2, Math.min(MAX_UNDO_STEPS, Math.floor(SNAPSHOT_BYTES / (F * J * 7 * 8)))),
  };
}

function capitalise(text) {
  return text ? text[0].toUpperCase() + text.slice(1) : text;
}

function sentence(text) {
  return /[.!?]$/.test(text) ? text : `${text}.`;
}

function progress(text) {
  self.postMessage({ type: 'progress', text });
}

function transfer(value, list) {
  return { value, transfer: list };
}

// One request at a time, in order: a load never changes the clip under an in-between.
let queue = Promise.resolve();
self.onmessage = ({ data }) => {
  queue = queue.then(() => serve(data));
};

async function serve({ id, type, ...args }) {
  try {
    if (!handlers[type]) throw new Error(`unknown request '${type}'`);
    if (type !== 'init' && !silk) throw new Error('the core is not loaded yet');
    const out = await handlers[type](args);
    if (out && out.transfer) self.postMessage({ id, ok: true, result: out.value }, out.transfer);
    else self.postMessage({ id, ok: true, result: out });
  } catch (e) {
    self.postMessage({ id, ok: false, error: e?.message ?? String(e) });
  }
}
