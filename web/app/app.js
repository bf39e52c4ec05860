// The SILK in-betweening page: wires the Worker (which owns the core), the 3D view, the
// timeline, playback and the controls. This thread only draws and handles input; files are
// read, parsed and in-betweened in the Worker, so the page stays responsive whatever is loaded.
import { toGlb } from '../gltf.js';
import { Messages } from './messages.js';
import { KeyEditor } from './editor.js';
import { watchFiles } from './files.js';
import { History } from './history.js';
import { Player } from './player.js';
import { Timeline } from './timeline.js';
import { Viewer } from './viewer.js';
import { CoreWorker } from './worker-client.js';
import { defaultKeys, formatKeys, keyList, planMessages, seconds } from './plan.js';

const $ = (id) => document.getElementById(id);
const SAMPLES = ['dataset-2_walk_normal_001.bvh', 'dataset-2_walk_normal_002.bvh', 'dataset-2_walk_normal_003.bvh',
  'dataset-2_run_normal_001.bvh', 'dataset-2_run_normal_002.bvh', 'dataset-2_run_normal_003.bvh'];
const sampleUrl = (name) => new URL(`../../samples/bandai/${name}`, import.meta.url).href;
const METHOD_NAMES = { silk: 'SILK', interp: 'Interpolation', zero: 'Zero velocity' };

const state = {
  core: null,          // from the Worker's init: { model, maxGap, context, ikModes }
  clip: null,          // the loaded clip (for display): name, frames, frameTime, parents, positions, ...
  source: null,        // where it came from, to reload it after a Worker restart
  flags: null,         // Uint8Array(frames): 1 at each key
  keys: new Int32Array(0),
  plan: { gaps: [], issues: [], filled: 0 },  // the core's plan of the keys, in the page's words
  plans: 0,            // plan requests sent: a reply to an older one is dropped
  planning: 0,         // plan requests not answered yet (idle() waits for them)
  method: 'silk',
  ik: 'off',           // one of the package's silk.ikModes (the toggle shows only where it has them)
  ikChosen: false,
  result: null,        // the last in-between: { positions, filled, gaps, ms, coreMs, endToEndMs, method }
  loading: false,
  running: false,
  pending: false,
  changedAt: 0,
  runs: 0,
  version: 0,          // the Worker's snapshot of the clip shown (edits start from it; undo goes back to one)
  draft: null,         // the newest edit of a gizmo drag, not sent yet
  unshown: [],         // when each drag event not yet on screen came (performance.now())
  timings: [],         // per drag event: milliseconds until a frame showing it was drawn (the last 1000)
  requests: 0,         // edits, undos and joins not answered yet (idle() waits for them)
};
const idleWaiters = [];

const messages = new Messages($('messages'), $('status'));
const viewer = new Viewer($('view'));
const player = new Player((f) => {
  viewer.show(f);
  timeline.set({ frame: f });
  $('scrub').value = String(f);
  $('frame').textContent = `${f} / ${state.clip ? state.clip.frames - 1 : 0}`;
  syncEditor();
});
const editor = new KeyEditor(viewer, { tools: document.querySelectorAll('input[name=tool]'), carry: $('carry'), hint: $('edit-hint') },
  { onPreview: preview, onCommit: commitEdit });
const history = new History({ onDrop: forgetSnapshots });
const timeline = new Timeline($('timeline'), {
  onKey: (f) => editKeys((flags) => { flags[f] ^= 1; }),
  onRange: (a, b, remove) => editKeys((flags) => flags.fill(remove ? 0 : 1, a, b + 1)),
  onScrub: (f) => { player.pause(); player.seek(f); },
});
const worker = new CoreWorker({
  onProgress: (text) => messages.setStatus(text, true),
  onCrash: (message) => recover(message),
});

// ---- loading --------------------------------------------------------------------------------

async function init() {
  messages.setStatus('loading the core and the model…', true);
  state.core = await worker.request('init');
  const modes = state.core.ikModes;
  $('ik-box').hidden = !modes;
  if (modes) {
    $('ik').replaceChildren(...modes.map((m) => new Option(m, m)));
    if (!state.ikChosen) state.ik = state.core.defaultIk ?? state.ik;
    if (!modes.includes(state.ik)) state.ik = modes[0];
    $('ik').value = state.ik;
  }
}

/** Loads a clip in the Worker; on failure the page keeps what it showed and says why. */
async function load(source, label) {
  state.loading = true;
  player.pause();
  messages.setStatus(`loading ${label}…`, true);
  let clip;
  try {
    clip = await worker.request('load', source);
  } catch (e) {
    state.loading = false;
    const still = state.clip ? ` The page still shows ${state.clip.name}.` : '';
    messages.set('file', [{ level: 'error', text: `${sentence(e.message)}${still}` }]);
    messages.setStatus(`could not load ${label}`);
    settle();
    return false;
  }
  state.source = { source, label };
  present(clip);
  state.flags = defaultKeys(clip.frames, clip.limits.context, clip.limits.fps);
  history.reset({ flags: state.flags.slice(), version: clip.version });
  // The new clip is drawn before the Worker starts on it: rendering (software WebGL on a small
  // machine) and a long in-between would otherwise compete for the same cores.
  await nextPaint();
  state.loading = false;  // only now: idle() must not resolve between the load and its in-between
  keysChanged();
  return true;
}

/** Shows a clip from the Worker (loaded, joined, or another snapshot's): its notes, skeleton and figure. */
function present(clip) {
  state.clip = clip;
  state.version = clip.version ?? state.version;
  state.result = null;
  history.limit = clip.undoSteps;
  const notes = [];
  const silkRadio = document.querySelector('input[name=method][value=silk]');
  silkRadio.disabled = !clip.fits;
  if (!clip.fits) {
    notes.push({ level: 'warn', text: clip.fitMessage });
    if (state.method === 'silk') setMethod('interp');
  } else {
    notes.push({ level: 'info', text: `SILK is on for this clip: ${howSilkReads(clip)}.` });
    if (state.method !== 'silk' && state.autoSwitched) setMethod('silk');
  }
  messages.set('file', notes);
  const fps = clip.frameTime > 0 ? fpsText(1 / clip.frameTime) : '?';
  $('clip-info').textContent = `${clip.name}: ${clip.frames} frames at ${fps} fps, ${clip.names.length} joints`;
  showSkeleton(clip);
  viewer.setClip(clip);
  $('scrub').max = String(clip.frames - 1);
  editor.setClip(clip);
  player.setClip(clip.frames, clip.frameTime);
  $('download').disabled = $('download-glb').disabled = false;
}

/** A message as a sentence: the core's and the reader's end without a full stop. */
const sentence = (text) => (/[.!?]$/.test(text) ? text : `${text}.`);

const fpsText = (fps) => String(Number(fps.toFixed(fps < 10 ? 2 : 1)));

/** How SILK reaches the clip, before a run says so itself (result.retargeting). */
function howSilkReads(clip) {
  if (clip.direct) return "the model's own skeleton at 30 fps, read as it is";
  const fps = clip.limits.fps, resampled = Math.abs(fps - 30) > 0.03 ? `, resampled from ${fpsText(fps)} fps to 30` : '';
  return `its skeleton is mapped onto the model's (${clip.mapping.parts.length} body parts) and retargeted${resampled}`;
}

/** The Skeleton box: SILK's limits in the clip's frames and seconds, how it is retargeted, and the mapping. */
function showSkeleton(clip) {
  const { fps, context, maxGap } = clip.limits;
  $('limits').textContent = clip.fits
    ? `SILK reads ${context} context frames (${seconds(context / fps)}) and fills gaps of up to ${maxGap} frames (${seconds(maxGap / fps)}) at ${fpsText(fps)} fps.`
    : 'SILK is off: no limits.';
  showRetargeting();
  const list = $('mapping-parts');
  if (!clip.mapping) {
    $('mapping-summary').textContent = 'not a humanoid';
    const li = document.createElement('li');
    li.textContent = clip.mappingError;
    list.replaceChildren(li);
    return;
  }
  const by = clip.mapping.givenBy ? `, given by ${clip.mapping.givenBy}` : '';
  $('mapping-summary').textContent = `mapping: ${clip.mapping.parts.length} body parts, up ${clip.mapping.up}${by}`;
  list.replaceChildren(...clip.mapping.parts.map(({ part, joint, reason }) => {
    const li = document.createElement('li');
    const name = document.createElement('b'), why = document.createElement('span');
    name.textContent = part;
    why.className = 'reason';
    why.textContent = reason;
    li.append(name, ` → ${joint}`, why);
    li.title = reason;
    return li;
  }));
}

/** The last SILK run's own line once there is one; before, what it will do. */
function showRetargeting() {
  const clip = state.clip, r = state.result;
  let text = '';
  if (clip?.fits) {
    if (r?.method !== 'silk') text = `SILK: ${howSilkReads(clip)}.`;
    else text = r.retargeting ? `SILK: ${r.retargeting}.` : "SILK: the model's own skeleton at 30 fps, no retargeting.";
  }
  $('retargeting').textContent = text;
}

async function recover(message) {
  messages.set('file', [{ level: 'error', text: `${message}. The page restarted it.` }]);
  state.loading = state.running = state.pending = false;
  worker.restart();
  try {
    await init();
    if (state.source) await load(state.source.source, state.source.label);
  } catch (e) {
    messages.set('file', [{ level: 'error', text: `${message}; restarting failed: ${e.message}` }]);
  }
  settle();
}

// ---- keys and in-betweening -----------------------------------------------------------------

function editKeys(change) {
  if (!state.clip) return;
  change(state.flags);
  record();
  keysChanged();
}

function keysChanged() {
  state.keys = keyList(state.flags);
  $('keys').value = formatKeys(state.keys);
  replanAndRun();  // the gizmo follows the keys with the in-between, drawn in its frame (see run)
}

/** The core's plan of the keys (from the Worker), shown; then the in-between. */
async function replanAndRun() {
  if (await replan()) schedule();
}

/** Asks the Worker for the plan of the current keys and shows it; false if newer keys came meanwhile. */
async function replan() {
  if (!state.clip) return false;
  const id = ++state.plans, keys = state.keys, method = state.method, clip = state.clip;
  state.planning += 1;
  let plan = null, failed = '';
  try {
    plan = await worker.request('plan', { keys, method });
  } catch (e) {
    failed = e.message;
  } finally {
    state.planning -= 1;
  }
  if (id !== state.plans || clip !== state.clip) {
    settle();
    return false;
  }
  state.plan = planMessages(keys, plan, { method, fps: clip.limits.fps });
  if (failed) state.plan.issues.push({ level: 'error', text: `The keys could not be planned: ${sentence(failed)}` });
  messages.set('keys', state.plan.issues);
  timeline.set({ frames: clip.frames, keys, gaps: state.plan.gaps, filled: state.result?.filled ?? null, frame: player.frame });
  return true;
}

function setMethod(method, { auto = true } = {}) {
  state.method = method;
  state.autoSwitched = auto;
  document.querySelector(`input[name=method][value=${method}]`).checked = true;
}

/** Asks for a new in-between; while one runs, the newest request waits (older ones are dropped). */
function schedule(at = performance.now()) {
  state.changedAt = at;
  if (state.running) {
    state.pending = true;
    return;
  }
  run();
}

async function run() {
  state.running = true;
  do {
    state.pending = false;
    const started = state.changedAt, method = state.method;
    const keys = state.keys;
    // A drag's newest step first: the Worker edits its clip, then in-betweens it (both asked at
    // once: it serves them in order). The edited take is drawn with the in-between, in one
    // frame: drawn alone, its frame would hold the in-between back by as much.
    const draft = state.draft, events = state.unshown.splice(0);
    state.draft = null;
    const edited = draft && previewEdit(draft);
    if (keys.length < 2 || !state.clip) {
      showTake(await edited);
      state.result = null;
      viewer.setResult(state.clip?.positions ?? null, null);
      syncEditor();
      messages.setStatus(state.clip ? 'Nothing to fill: the in-between is the take.' : '');
      continue;
    }
    if (!draft) messages.setStatus(`${METHOD_NAMES[method]}: in-betweening ${state.plan.filled} frames…`, true);
    let r, take;
    try {
      const asked = worker.request('inbetween', { keys, method, ik: state.ik });
      take = await edited;
      r = await asked;
    } catch (e) {
      showTake(take);
      syncEditor();
      if (!state.pending) {
        messages.add('keys', 'error', `${METHOD_NAMES[method]} failed: ${e.message}`);
        messages.setStatus(`${METHOD_NAMES[method]} failed (the view shows the last result).`);
      }
      continue;
    }
    // The keys changed meanwhile: only the newest is shown. A drag shows every step it gets,
    // the newest at hand, while the next one runs: dropping the ones overtaken would show
    // nothing until the drag stops.
    if (state.pending && !draft) continue;
    showTake(take);
    viewer.setResult(r.positions, r.filled);
    if (!draft) timeline.set({ filled: r.filled });  // a drag changes poses, not which frames are filled
    state.result = r;
    // The gizmo is put on the key (or taken off) here, with the new poses: a frame of its own
    // just before them would hold this thread while the Worker's answer waits.
    syncEditor();
    const drawn = viewer.rendered().then((at) => {
      for (const t of events) state.timings.push(at - t);
      state.timings.splice(0, state.timings.length - 1000);
      shown(r, method, at - started, draft ? 'drag' : 'key change');
    });
    // A drag's next step need not wait for this one's frame: the Worker starts on it while
    // this thread draws.
    if (!draft) await drawn;
  } while (state.pending);
  state.running = false;
  settle();
}

/** The status line once an in-between is on screen, `endToEndMs` after the change it shows. */
function shown(r, method, endToEndMs, change) {
  r.endToEndMs = endToEndMs;
  state.runs += 1;
  showRetargeting();
  const frames = r.gaps.reduce((n, g) => n + g.length, 0);
  const status = $('status');
  status.dataset.ms = r.ms.toFixed(2);
  status.dataset.endToEnd = r.endToEndMs.toFixed(2);
  status.dataset.method = method;
  messages.setStatus(`${METHOD_NAMES[method]}: ${frames} frame${frames === 1 ? '' : 's'} in ${r.gaps.length} gap${r.gaps.length === 1 ? '' : 's'}, ` +
    `${r.ms.toFixed(1)} ms in the worker, ${r.endToEndMs.toFixed(1)} ms from the ${change} to the screen.`);
}

/** Resolves once what was drawn so far is on screen. */
function nextPaint() {
  return new Promise((resolve) => requestAnimationFrame(() => requestAnimationFrame(resolve)));
}

function settle() {
  if (state.loading || state.running || state.pending || state.planning || state.requests) return;
  while (idleWaiters.length) idleWaiters.shift()();
}

/** Downloads the result (or the take): 'bvh' as the Worker writes it, 'glb' made here from its motion. */
async function download(kind) {
  try {
    if (kind === 'glb') {
      const { name, motion } = await worker.request('motion');
      save(name, new Blob([await toGlb(motion)], { type: 'model/gltf-binary' }));
    } else {
      const { name, blob } = await worker.request('bvh');
      save(name, blob);
    }
  } catch (e) {
    messages.add('keys', 'error', `download failed: ${e.message}`);
  }
}

function save(name, blob) {
  const a = document.createElement('a');
  a.href = URL.createObjectURL(blob);
  a.download = name;
  document.body.append(a);
  a.click();
  a.remove();
  setTimeout(() => URL.revokeObjectURL(a.href), 60_000);
}

// ---- editing keys, undo and redo, joining ------------------------------------------------------
// The Worker edits its clip (the core's edits) and keeps a snapshot of it after each; the page
// keeps, for undo, its keys and which snapshot they go with.

/** A step of a gizmo drag (its pointer event came at `time`): in-betweened as soon as the Worker is free, the newest step only. */
function preview(change, time) {
  state.draft = change;
  state.unshown.push(time);
  schedule(time);
}

/** Sends a drag's step to the Worker: the edited take's positions, or null (the message says why the core refused it). */
async function previewEdit(change) {
  try {
    const { positions } = await worker.request('edit', { base: state.version, change });
    messages.set('edit', []);
    return positions;
  } catch (e) {
    messages.set('edit', [{ level: 'error', text: `The edit was not made: ${sentence(e.message)}` }]);
    return null;
  }
}

/** The take's poses after an edit (null: as they were). */
function showTake(positions) {
  if (!positions || !state.clip) return;
  state.clip.positions = positions;
  viewer.setTake(positions);
}

/** The end of a drag: the edit is kept as a new snapshot, and undo can take it back. */
async function commitEdit(change) {
  state.draft = null;
  state.unshown.length = 0;
  state.requests += 1;
  try {
    const { positions, version } = await worker.request('edit', { base: state.version, change, commit: true });
    state.version = version;
    showTake(positions);
    messages.set('edit', []);
    record();
  } catch (e) {
    messages.set('edit', [{ level: 'error', text: `The edit was not made: ${sentence(e.message)}` }]);
    await travel(history.present, { again: true });  // the Worker's clip may hold a step of the drag
  } finally {
    state.requests -= 1;
  }
  schedule();
}

/** The keys and the clip as they are now become a step of the history. */
function record() {
  history.push({ flags: state.flags.slice(), version: state.version });
  showHistory();
}

function undo() {
  if (!editor.dragging) travel(history.undo());
}

function redo() {
  if (!editor.dragging) travel(history.redo());
}

/** Goes to a state of the history: its keys, and its snapshot of the clip when that is another. */
async function travel(to, { again = false } = {}) {
  showHistory();
  if (!to || !state.clip) return;
  state.requests += 1;
  try {
    if (again || to.version !== state.version) {
      const clip = await worker.request('restore', { version: to.version });
      state.version = to.version;
      const same = clip.frames === state.clip.frames && clip.names.join('\n') === state.clip.names.join('\n');
      if (same) {
        state.clip = { ...clip, version: to.version };  // the same figure, other poses: the view stays
        editor.setClip(state.clip);
        viewer.setTake(clip.positions);
      } else {
        present({ ...clip, version: to.version });  // before or after a join
      }
    }
    state.flags = to.flags.slice();
    messages.set('edit', []);
    keysChanged();
  } catch (e) {
    messages.set('edit', [{ level: 'error', text: `Could not go back: ${sentence(e.message)}` }]);
  } finally {
    state.requests -= 1;
    settle();
  }
}

/** States the history let go: the Worker frees the snapshots no state kept refers to. */
function forgetSnapshots(dropped) {
  const kept = new Set(history.states().map((s) => s.version));
  const versions = [...new Set(dropped.map((s) => s.version))].filter((v) => !kept.has(v) && v !== state.version);
  if (versions.length) worker.request('forget', { versions }).catch(() => {});
}

function showHistory() {
  $('undo').disabled = !history.canUndo;
  $('redo').disabled = !history.canRedo;
}

/**
 * Joins a second clip after the one shown (its in-between): the transition's frames are the
 * only gap, for the method chosen to fill. The join is a clip like any other: edit, undo,
 * download.
 */
async function join(source, label) {
  if (!state.clip || state.loading) return;
  const transition = Number($('join-frames').value);
  player.pause();
  state.requests += 1;
  messages.setStatus(`joining ${label}…`, true);
  try {
    const clip = await worker.request('join', { source, transition });
    present(clip);
    state.flags = new Uint8Array(clip.frames);
    for (const k of clip.keys) state.flags[k] = 1;
    record();
    player.seek(clip.transitionStart);
    messages.set('edit', [{ level: 'info', text: `Joined ${label} after a transition of ${clip.transitionFrames} frames (${clip.transitionStart}–${clip.transitionStart + clip.transitionFrames - 1}), its start turned and moved to where the first clip ends.` }]);
    await nextPaint();
    keysChanged();
  } catch (e) {
    messages.set('edit', [{ level: 'error', text: `Could not join ${label}: ${sentence(e.message)} The page still shows ${state.clip.name}.` }]);
    messages.setStatus(`could not join ${label}`);
  } finally {
    state.requests -= 1;
    settle();
  }
}

/** The gizmo on the key shown, or a line saying why there is none. */
function syncEditor() {
  editor.update({ frame: player.frame, flags: state.flags, enabled: !!state.clip && !player.playing && !state.loading });
}

/** The previous (-1) or next (+1) key from the frame shown. */
function stepKey(direction) {
  const keys = state.keys, f = player.frame;
  const next = direction < 0 ? [...keys].reverse().find((k) => k < f) : keys.find((k) => k > f);
  if (next !== undefined) player.step(next - f);
}

// ---- controls -------------------------------------------------------------------------------

$('sample').replaceChildren(new Option('samples…', ''), ...SAMPLES.map((s) => new Option(s.replace('.bvh', ''), s)));
$('sample').addEventListener('change', (e) => {
  const name = e.target.value;
  e.target.value = '';
  if (name) load({ url: sampleUrl(name), name }, name);
});
watchFiles({ input: $('file'), dropHint: $('drop'), onFile: (file) => load({ file }, file.name) });
$('join-sample').replaceChildren(new Option('a sample…', ''), ...SAMPLES.map((s) => new Option(s.replace('.bvh', ''), s)));
$('join-sample').addEventListener('change', (e) => {
  const name = e.target.value;
  e.target.value = '';
  if (name) join({ url: sampleUrl(name), name }, name);
});
$('join-file').addEventListener('change', (e) => {
  const file = e.target.files?.[0];
  e.target.value = '';  // the same file again must join again
  if (file) join({ file }, file.name);
});
$('undo').addEventListener('click', undo);
$('redo').addEventListener('click', redo);
for (const radio of document.querySelectorAll('input[name=method]'))
  radio.addEventListener('change', () => {
    setMethod(radio.value, { auto: false });
    replanAndRun();
  });
$('ik').addEventListener('change', () => {
  state.ik = $('ik').value;
  state.ikChosen = true;
  if (state.method === 'silk') schedule();
});
$('mode').addEventListener('change', () => {
  viewer.setMode($('mode').value);
  syncEditor();  // the figure edited moved, or is another
});
$('follow').addEventListener('change', () => viewer.setFollow($('follow').checked));
$('keys').addEventListener('change', async () => {
  if (!state.clip) return;
  const clip = state.clip;
  state.planning += 1;  // idle() waits for the core's reading of the text
  let keys;
  try {
    keys = await worker.request('keys', { text: $('keys').value });
  } catch (e) {
    // In place of the last such message, not beside it: the plan's own notes stay.
    if (clip === state.clip) messages.set('keys', [...state.plan.issues, { level: 'error', text: `Keys not changed: ${sentence(e.message)}` }]);
  }
  state.planning -= 1;
  if (!keys || clip !== state.clip) return settle();
  state.flags = new Uint8Array(clip.frames);
  for (const k of keys) state.flags[k] = 1;
  record();
  keysChanged();  // plans again before idle() can resolve
});
$('keys-default').addEventListener('click', () => editKeys((flags) => flags.set(defaultKeys(flags.length, state.clip.limits.context, state.clip.limits.fps))));
$('keys-clear').addEventListener('click', () => editKeys((flags) => flags.fill(0)));
$('download').addEventListener('click', () => download('bvh'));
$('download-glb').addEventListener('click', () => download('glb'));
$('play').addEventListener('click', togglePlay);
$('back').addEventListener('click', () => player.step(-1));
$('fwd').addEventListener('click', () => player.step(1));
$('scrub').addEventListener('input', () => { player.pause(); player.seek(Number($('scrub').value)); });
$('speed').addEventListener('change', () => { player.speed = Number($('speed').value); });
setInterval(() => { $('play').textContent = player.playing ? 'Pause' : 'Play'; }, 200);

function togglePlay() {
  player.toggle();
  syncEditor();  // no gizmo while playing
}
document.addEventListener('keydown', (e) => {
  if (e.target instanceof HTMLInputElement && e.target.type !== 'range' && e.target.type !== 'radio' && e.target.type !== 'checkbox') return;
  if (e.target instanceof HTMLSelectElement) return;
  const command = e.ctrlKey || e.metaKey;
  if (command && (e.key === 'z' || e.key === 'Z')) (e.shiftKey ? redo : undo)();
  else if (command && (e.key === 'y' || e.key === 'Y')) redo();
  else if (command) return;
  else if (e.key === ' ') togglePlay();
  else if (e.key === 'ArrowLeft') player.step(-1);
  else if (e.key === 'ArrowRight') player.step(1);
  else if (e.key === 'k' || e.key === 'K') editKeys((flags) => { flags[player.frame] ^= 1; });
  else if (e.key === '[' || e.key === ']') stepKey(e.key === '[' ? -1 : 1);
  else return;
  e.preventDefault();
});

// ---- for tests and benches ------------------------------------------------------------------

const ready = (async () => {
  try {
    await init();
    await load({ url: sampleUrl(SAMPLES[0]), name: SAMPLES[0] }, SAMPLES[0]);
  } catch (e) {
    messages.set('file', [{ level: 'error', text: `The page could not start: ${e.message}` }]);
    messages.setStatus('not ready');
  }
  await idle();
})();

function idle() {
  return new Promise((resolve) => {
    idleWaiters.push(resolve);
    settle();
  });
}

window.silkApp = {
  ready,
  idle,
  state: () => ({
    clip: state.clip && { name: state.clip.name, frames: state.clip.frames, joints: state.clip.names.length, fits: state.clip.fits,
      direct: state.clip.direct, limits: state.clip.limits, mappingError: state.clip.mappingError,
      mapping: state.clip.mapping && Object.fromEntries(state.clip.mapping.parts.map((p) => [p.part, p.joint])) },
    retargeting: $('retargeting').textContent, limits: $('limits').textContent,
    keys: $('keys').value, method: state.method, ikModes: state.core?.ikModes ?? null, runs: state.runs,
    result: state.result && { method: state.result.method, ms: state.result.ms, coreMs: state.result.coreMs, endToEndMs: state.result.endToEndMs, gaps: state.result.gaps, skipped: state.result.skipped, retargeting: state.result.retargeting },
    gaps: state.plan.gaps, messages: [...document.querySelectorAll('#messages li')].map((li) => ({ level: li.dataset.level, text: li.textContent })),
    frame: player.frame, version: state.version, canUndo: history.canUndo, canRedo: history.canRedo,
    edit: { tool: editor.tool, gizmo: editor.gizmo.tool, end: editor.end, joint: editor.joint, hint: $('edit-hint').textContent },
  }),
  pixelStats: () => viewer.pixelStats(),
  viewer,
  timeline,
  /** Where the gizmo's handle `axis` ('X', 'XZ', 'Y', ...) is grabbed (client pixels), or null. */
  gizmoHandle: (axis) => editor.gizmo.handlePoint(axis),
  /** Where joint j of the figure edited is drawn (client pixels). */
  jointPoint: (j) => editor.gizmo.screenPoint(viewer.shownJoints().joints[j]),
  /** Per drag event, the milliseconds until a frame showing it was drawn; emptied by each call. */
  takeTimings: () => state.timings.splice(0),
  setKeys(text) {
    $('keys').value = text;
    $('keys').dispatchEvent(new Event('change'));
  },
};
