// SILK motion in-betweening in JavaScript: the C++ core compiled to WebAssembly, for browsers
// (main thread or worker) and Node (whose entry, node.js, adds reading file: URLs from disk).
//
//   import { createSilk } from 'silk-web';
//   const silk = await createSilk();                       // the shipped model
//   const clip = silk.parseBvh(text, 'walk.bvh');          // throws "walk.bvh:12: expected ..."
//   const { clip: filled, gaps } = await silk.inbetween(clip, '0-9,40,80');
//   download(filled.toBvh());
//
// ONNX Runtime Web is not imported here: `import { ortBackend } from 'silk-web/ort'` and
// createSilk({ backend: ortBackend }) opt in, so a bundle without it leaves its 29 MB out.
//
// Every clip and the Silk object hold wasm memory: dispose() frees it at once. A clip left to
// the garbage collector is freed too, but late: the collector does not see wasm memory
// (web/README.md, "Lifetimes").

import { Clip, mappingText } from './clip.js';
import { check, describe, loadBytes, loadCore, nextTask, own, release, resolveUrl } from './core.js';

export { Clip };

/** Where the shipped model lies in the package. */
export const defaultModelUrl = new URL('../models/silk-small-bandai.safetensors', import.meta.url);

const METHODS = ['silk', 'interp', 'zero'];
/** What the core's messages call options.mapping. */
const MAPPING_SOURCE = 'options.mapping';
/**
 * The longest maxGap createSilk accepts, in model frames: 30 s. The network's buffers grow
 * with the square of its window (context + gap + 1 tokens): about 15 MB of wasm memory here,
 * 1.4 GB at 10,000, where the heap runs out. The model was trained on gaps of up to 30 frames.
 */
export const MAX_GAP_LIMIT = 900;

/**
 * Loads the core and the model.
 *  modelBytes  the model's .safetensors (Uint8Array or ArrayBuffer); null: no model, only
 *              the interp and zero methods
 *  modelUrl    where to load the model from instead (default: the shipped model)
 *  backend     'wasm' (the core's own engine), or ortBackend from 'silk-web/ort' (ONNX
 *              Runtime Web runs the network; an import of its own, so that bundles without it
 *              leave ONNX Runtime out)
 *  onnxBytes, onnxUrl  the same model as .onnx, for ortBackend (default: modelUrl with .onnx)
 *  ortWasmPaths  where ONNX Runtime Web's own .wasm files are served, when not beside it
 *  maxGap      the longest gap SILK fills, 1 to MAX_GAP_LIMIT model frames (default the
 *              core's, 120: 4 s; silk.limitsFor(clip) gives it in a clip's frames)
 *  wasmBinary, wasmUrl  where the core's .wasm comes from (default: beside this file)
 */
export async function createSilk(options = {}) {
  options = optionsObject(options, "createSilk's options", "{ maxGap: 60 }");
  const backend = backendOf(options.backend);
  const core = await loadCore(options);
  const defaults = core.defaults();
  const { maxGap = defaults.maxGap } = options;
  if (!Number.isInteger(maxGap) || maxGap < 1 || maxGap > MAX_GAP_LIMIT)
    throw new RangeError(`maxGap is ${describe(maxGap)}: expected a whole number of model frames (${defaults.modelFps} fps) from 1 to ${MAX_GAP_LIMIT} (${MAX_GAP_LIMIT / defaults.modelFps} s)`);

  let modelBytes = options.modelBytes;
  const modelUrl = resolveUrl(options.modelUrl ?? defaultModelUrl);
  if (modelBytes === undefined) modelBytes = await loadModelBytes(modelUrl);
  const model = modelBytes === null ? null : check(core, core.parseModel(bytesOf(modelBytes), modelName(options, modelUrl)));

  let network = null;
  if (backend !== 'wasm') {
    try {
      network = await outsideNetwork(backend, options, model, modelUrl);
    } catch (e) {
      model?.delete();
      throw e;
    }
  }
  return new Silk(core, model, network, backend === 'wasm' ? 'wasm' : backend.name, maxGap);
}

/**
 * 'wasm', or a backend that runs the network outside the core ({ name, createNetwork }, such
 * as ortBackend of ./ort.js). The string 'ort' is refused with the import that gives it:
 * importing ONNX Runtime from here would put it in every bundle.
 */
function backendOf(backend = 'wasm') {
  if (backend === 'wasm') return backend;
  if (backend === 'ort')
    throw new Error("the 'ort' backend is an import of its own: import { ortBackend } from 'silk-web/ort' and pass { backend: ortBackend }");
  if (backend && typeof backend === 'object' && typeof backend.name === 'string' && typeof backend.createNetwork === 'function')
    return backend;
  throw new Error(`unknown backend ${describe(backend)}: expected 'wasm' or ortBackend from 'silk-web/ort'`);
}

async function outsideNetwork(backend, options, model, modelUrl) {
  if (!model) throw new Error(`the '${backend.name}' backend needs a model: give modelBytes or modelUrl`);
  const onnxUrl = resolveUrl(options.onnxUrl ?? modelUrl.href.replace(/\.safetensors$/, '.onnx'));
  const onnxBytes = options.onnxBytes ?? await loadModelBytes(onnxUrl);
  return backend.createNetwork(bytesOf(onnxBytes), { wasmPaths: options.ortWasmPaths });
}

async function loadModelBytes(url) {
  try {
    return await loadBytes(url);
  } catch (e) {
    throw new Error(`cannot load the model from ${url} (${e.message}): give modelBytes, or modelBytes: null for interpolation only`);
  }
}

function modelName(options, url) {
  if (options.modelName) return options.modelName;
  return options.modelBytes ? 'the model' : decodeURIComponent(url.pathname.split('/').pop());
}

/** `options` as an object ({} for undefined); anything else is refused, naming it. */
function optionsObject(options, what, example) {
  if (options === undefined) return {};
  if (options === null || typeof options !== 'object' || Array.isArray(options))
    throw new TypeError(`${what} are an object such as ${example}, not ${describe(options)}`);
  return options;
}

/**
 * Keys as the core's parser reads them. An array is checked exactly as text is: its numbers
 * are written out as the text a user would type ("0,1.5,80") and parsed by the same rules,
 * so 1.5, NaN, -1 or 2**32 + 40 are refused with the same message as in a string.
 */
function keysText(keys) {
  if (typeof keys === 'string') return keys;
  if (Array.isArray(keys) || (ArrayBuffer.isView(keys) && !(keys instanceof DataView))) {
    return Array.from(keys, (key, i) => {
      if (typeof key !== 'number') throw new TypeError(`keys[${i}] is ${describe(key)}: expected a frame number`);
      return String(key);
    }).join(',');
  }
  throw new TypeError(`keys are text such as '0-9,40,80' or an array of frame numbers, not ${describe(keys)}`);
}

function bytesOf(data) {
  return data instanceof Uint8Array ? data : new Uint8Array(data);
}

export class Silk {
  #core;
  #model;
  #network;
  #engines = new Map();  // method (and IK) -> wasm engine, built once: re-in-betweening reuses its network
  #maxGap;
  #disposed = false;
  #running = 0;  // 'ort' in-betweens under way: dispose() releases the network after the last

  /** @internal Use createSilk(). */
  constructor(core, model, network, backend, maxGap) {
    this.#core = core;
    this.#model = model && own(this, model);
    this.#network = network;
    this.#maxGap = maxGap;
    this.backend = backend;
    /** The longest gap SILK fills, in model frames (30 fps); longer gaps are refused with a message. */
    this.maxGap = maxGap;
    /** The model's description ({ preset, profile, joints, context, velocityMode, ... }), or null. */
    const info = model?.info();
    this.model = info ? Object.freeze({ ...info, training: JSON.parse(info.training) }) : null;
    const { modelFps, context: defaultContext } = core.defaults();
    const context = this.model?.context ?? defaultContext;
    /**
     * SILK's limits on the model's time: { fps: 30, context, contextSeconds, maxGap,
     * maxGapSeconds } (context and maxGap in model frames). limitsFor(clip) gives them in a
     * clip's frames.
     */
    this.limits = Object.freeze({ fps: modelFps, context, contextSeconds: context / modelFps, maxGap, maxGapSeconds: maxGap / modelFps });
    /**
     * The IK settings of options.ik, in order: 'off' (the network alone), 'limbs' (each arm
     * and leg reaches toward the network's predicted positions), 'limbs+feet' (and feet held
     * still while they touch the ground). Frozen.
     */
    this.ikModes = Object.freeze([...core.ikModes()]);
    /** The IK setting used when options.ik is not given (the CLI's default). */
    this.defaultIk = core.defaultIkMode();
    /** Whether SILK averages each gap with its mirror's when options.mirror is not given (the CLI's default). */
    this.defaultMirror = core.defaults().mirror;
    /** The LaFAN1 benchmark metrics on global poses of S windows × L frames (window-major). */
    this.metrics = Object.freeze({
      /** Mean per-frame L2 distance of the global quaternions (Float64Array F·J·4 each). */
      l2q: (truth, prediction, joints) => check(this.#live(), core.l2q(truth, prediction, joints)),
      /** Mean per-frame L2 distance of the global positions (F·J·3 each), divided by std (J·3). */
      l2p: (truth, prediction, joints, std) => check(this.#live(), core.l2p(truth, prediction, joints, std)),
      /** NPSS of the global quaternions (F·J·4 each) in windows of windowLength frames. */
      npss: (truth, prediction, joints, windowLength) => check(this.#live(), core.npss(truth, prediction, joints, windowLength)),
    });
  }

  /** Parses BVH text; throws an Error with the reader's message ("name:line: expected ..."). */
  parseBvh(text, name = 'clip.bvh') {
    const core = this.#live();
    if (typeof text !== 'string') throw new TypeError(`parseBvh reads BVH text (a string), not ${describe(text)}`);
    if (typeof name !== 'string') throw new TypeError(`parseBvh's name is a string, not ${describe(name)}`);
    return new Clip(core, check(core, core.parseBvh(text, name)));
  }

  /**
   * SILK's limits in the frames of a clip (or of a frame time in seconds), from the core:
   * { fps, frameTime, context, contextSeconds, maxGap, maxGapSeconds }. context is the
   * model's context on the clip's time (1/3 s); maxGap the longest gap, in the clip's frames,
   * that spans at most silk.maxGap model frames.
   */
  limitsFor(clip) {
    const core = this.#live();
    if (typeof clip !== 'number' && !(clip instanceof Clip)) throw new TypeError(`limitsFor takes a Clip or a frame time in seconds, not ${describe(clip)}`);
    const frameTime = typeof clip === 'number' ? clip : clip.frameTime;  // any module's clip: only its time is read
    const { context, maxGap } = check(core, core.clipLimits(frameTime, this.limits.context, this.maxGap));
    return Object.freeze({ fps: 1 / frameTime, frameTime, context, contextSeconds: context * frameTime, maxGap, maxGapSeconds: maxGap * frameTime });
  }

  /**
   * True when SILK runs on the clip as it is: the model's own skeleton at 30 fps. Any other
   * humanoid is retargeted onto the model's skeleton and resampled (result.retargeting says how).
   */
  fitsDirectly(clip) {
    const core = this.#live(), handle = Clip.handleOf(clip, core);
    return !!this.#model && core.fitsDirectly(this.#model, handle);
  }

  /**
   * Whether SILK runs on the clip, decided as a run decides it: { runs, direct, reason }.
   * direct: the model's own skeleton at 30 fps, read as it is; reason: why SILK does not run
   * (not a humanoid, or no model). The retargeting is measured here and kept for the runs.
   */
  fit(clip) {
    const core = this.#live(), handle = Clip.handleOf(clip, core);
    if (!this.#model) return Object.freeze({ runs: false, direct: false, reason: 'no model is loaded: interpolation and zero velocity only' });
    return Object.freeze(check(core, core.silkFit(this.#model, handle)));
  }

  /**
   * What inbetween(clip, keys, options) will do, from the core's planner: { limits, gaps,
   * filled, unusable }. Keys and options are read as inbetween reads them. gaps: { startKey,
   * target, length, modelFrames, usable, reason, contextBeforeClip, contextNotKeys }; a gap
   * that is not usable (longer than limits.maxGap, SILK only) is refused by inbetween, or left
   * as it is with options.skipLongGaps. contextBeforeClip: context frames before frame 0 (frame
   * 0 stands in); contextNotKeys: context frames in gaps left as they are.
   */
  plan(clip, keys, options) {
    options = optionsObject(options, "plan's options", "{ method: 'interp' }");
    const core = this.#live(), handle = Clip.handleOf(clip, core);
    const method = this.#method(options);
    const { limits, gaps, filled, unusable } = check(core, core.plan(method === 'silk' ? this.#model : null, handle.frameCount(),
      handle.frameTime(), this.#keys(handle, keys), method, this.#maxGap));
    const frameTime = handle.frameTime();
    return {
      limits: Object.freeze({ fps: limits.fps, frameTime, context: limits.context, contextSeconds: limits.context * frameTime,
        maxGap: limits.maxGap, maxGapSeconds: limits.maxGap * frameTime }),
      gaps, filled, unusable,
    };
  }

  /** Keys such as "0-9,40,80" as an Int32Array of frames; throws naming the bad item. */
  parseKeys(text, frames) {
    const core = this.#live();
    if (typeof text !== 'string') throw new TypeError(`parseKeys reads text such as '0-9,40,80', not ${describe(text)}`);
    if (!Number.isInteger(frames) || frames < 0 || frames > 2 ** 31 - 1)
      throw new RangeError(`parseKeys' frames is ${describe(frames)}: expected the clip's frame count, a whole number`);
    return check(core, core.parseKeys(text, frames));
  }

  /**
   * Fills every gap between consecutive keys (frame numbers, increasing: text such as
   * "0-9,40,80", or an array or typed array, read exactly as the same keys as text). Resolves to { clip, filled, gaps, ms }: the new
   * clip, a Uint8Array with 1 at each in-betweened frame, the gaps as { startKey, target,
   * length }, and the milliseconds it took, and retargeting: how the clip reached the model
   * ("retargeted onto the model's skeleton (scale 0.932), resampled from 120 fps to 30"; ''
   * for the model's own skeleton at 30 fps). options.method: 'silk' (default), 'interp' or
   * 'zero'. options.ik (silk only): one of silk.ikModes, 'off', 'limbs' or 'limbs+feet'
   * (default silk.defaultIk, 'limbs+feet', as silk inbetween). options.mirror (silk only):
   * in-between each gap also mirrored left for right and average the two, two network passes
   * (default silk.defaultMirror, as silk inbetween). options.mapping (silk only):
   * this run's mapping of the skeleton (JSON text or an object, as clip.setMapping takes) in
   * place of clip.mapping. options.skipLongGaps (silk only): leave a gap longer than SILK
   * fills as it is, listed in skipped ({ startKey, target, length }), instead of refusing the
   * keys (silk.plan says which in advance). SILK runs on any humanoid; the retargeting is
   * measured once per clip (and mapping) and reused by every run on it.
   */
  async inbetween(clip, keys, options) {
    const result = await this.#inbetween(clip, keys, optionsObject(options, "inbetween's options", "{ method: 'interp' }"));
    // The event loop's turn lets the clips a caller dropped be freed (see nextTask).
    await nextTask();
    return result;
  }

  async #inbetween(clip, keys, options) {
    const method = options.method ?? 'silk';
    if (method !== 'silk' || !this.#network) return this.inbetweenSync(clip, keys, options);
    const core = this.#live(), handle = Clip.handleOf(clip, core);
    const ik = this.#ik(options), mirror = this.#mirror(options);
    const started = performance.now();
    const network = this.#network;
    const steps = check(core, core.createSteps(this.#requireModel(), handle, this.#keys(handle, keys), this.#maxGap,
      skipLongGaps(options), ik, mirror, mappingText(options.mapping), MAPPING_SOURCE));
    this.#running += 1;
    try {
      while (!steps.done()) check(core, steps.apply(await network.run(steps.tokens(), steps.tokenCount())));
      return this.#result(check(core, steps.result()), started);
    } finally {
      steps.delete();
      if (--this.#running === 0 && this.#disposed) this.#releaseNetwork();
    }
  }

  /** inbetween() without a promise, for the wasm backend (and interp or zero on either). */
  inbetweenSync(clip, keys, options) {
    options = optionsObject(options, "inbetweenSync's options", "{ method: 'interp' }");
    const core = this.#live(), handle = Clip.handleOf(clip, core);
    const method = this.#method(options);
    if (method === 'silk' && this.#network) throw new Error(`the '${this.backend}' backend runs its network asynchronously: use inbetween()`);
    const ik = this.#ik(options), mirror = this.#mirror(options);
    const started = performance.now();
    const mapping = method === 'silk' ? mappingText(options.mapping) : '';
    const engine = this.#engine(method, ik, skipLongGaps(options), mirror);
    const result = check(core, engine.run(handle, this.#keys(handle, keys), mapping, MAPPING_SOURCE));
    return this.#result(result, started);
  }

  /**
   * Two takes as one clip, for SILK to fill a transition between them: `a`, then
   * options.transition frames (default 30, in a's frames), then `b` turned and moved on the
   * ground so that it starts facing where `a` ends facing, where a's hips would be after the
   * transition at their speed over a's last frames (the core's join_clips). `b` is resampled
   * to a's frame rate; a `b` of another skeleton is retargeted onto a's through the model's
   * skeleton (no model, or a model that is not a humanoid: refused, saying why). Returns
   * { clip, keys, transitionStart, transitionFrames }: a new Clip of a's skeleton and
   * mapping (the caller owns it: dispose() it), every frame of a and b as keys (Int32Array;
   * inbetween(clip, keys) fills the transition, which holds an interpolation until then),
   * and the transition's first frame (a.frames) and length. The clip comes from no text:
   * toBvh() prints it whole.
   */
  joinClips(a, b, options) {
    options = optionsObject(options, "joinClips' options", '{ transition: 30 }');
    const core = this.#live(), first = Clip.handleOf(a, core), second = Clip.handleOf(b, core);
    const { transition = 30 } = options;
    if (!Number.isInteger(transition) || transition < 1 || transition > 2 ** 31 - 1)
      throw new RangeError(`joinClips' transition is ${describe(transition)}: expected a whole number of frames, at least 1`);
    const name = `${first.name()} + ${second.name()}`;
    const { clip, keys, transitionStart, transitionFrames } = check(core, core.joinClips(first, second, transition, this.#model, name));
    return { clip: new Clip(core, clip), keys, transitionStart, transitionFrames };
  }

  /**
   * Frees the model and the networks (clips are freed by their own dispose()); every later
   * call is refused. An 'ort' in-between under way finishes first: the network is released
   * after it.
   */
  dispose() {
    if (this.#disposed) return;
    this.#disposed = true;
    release(this, this.#model);  // and forgets the engines' registrations: they go here
    for (const engine of this.#engines.values()) engine.delete();
    this.#engines.clear();
    this.#model = null;  // a run under way holds the model itself
    if (this.#running === 0) this.#releaseNetwork();
  }

  #releaseNetwork() {
    this.#network?.dispose();
    this.#network = null;
  }

  /** The core, unless this object has been disposed. */
  #live() {
    if (this.#disposed) throw new Error('this Silk object has been disposed: createSilk() makes a new one');
    return this.#core;
  }

  #method(options) {
    const method = options.method ?? 'silk';
    if (!METHODS.includes(method)) throw new Error(`unknown method '${method}': expected silk, interp or zero`);
    return method;
  }

  #ik(options) {
    const ik = options.ik ?? this.defaultIk;
    if (!this.ikModes.includes(ik)) throw new Error(`unknown IK setting '${ik}': expected ${this.ikModes.join(', ')}`);
    return ik;
  }

  #mirror(options) {
    const mirror = options.mirror ?? this.defaultMirror;
    if (typeof mirror !== 'boolean') throw new TypeError(`options.mirror is true or false, not ${describe(mirror)}`);
    return mirror;
  }

  #engine(method, ik, skip, mirror) {
    // IK, skipping and mirroring are SILK's only
    const key = method === 'silk' ? `silk ${ik}${skip ? ' skip' : ''}${mirror ? ' mirror' : ''}` : method;
    let engine = this.#engines.get(key);
    if (!engine) {
      if (method === 'silk') this.#requireModel();
      engine = own(this, check(this.#core, this.#core.createEngine(this.#model, method, this.#maxGap, ik, skip, mirror)));
      this.#engines.set(key, engine);
    }
    return engine;
  }

  #requireModel() {
    if (!this.#model) throw new Error("no model is loaded: createSilk() with a model, or method 'interp'");
    return this.#model;
  }

  #keys(handle, keys) {
    return check(this.#core, this.#core.parseKeys(keysText(keys), handle.frameCount()));
  }

  #result({ clip, filled, gaps, skipped, ms, retargeting }, started) {
    return { clip: new Clip(this.#core, clip), filled, gaps: gapList(gaps), skipped: gapList(skipped), ms: performance.now() - started, coreMs: ms, retargeting };
  }
}

/** Gaps from the core's (start key, target) pairs. */
function gapList(pairs) {
  const list = [];
  for (let i = 0; i < pairs.length; i += 2) list.push({ startKey: pairs[i], target: pairs[i + 1], length: pairs[i + 1] - pairs[i] - 1 });
  return list;
}

/** options.skipLongGaps, a boolean (default false). */
function skipLongGaps(options) {
  const skip = options.skipLongGaps ?? false;
  if (typeof skip !== 'boolean') throw new TypeError(`options.skipLongGaps is true or false, not ${describe(skip)}`);
  return skip;
}
