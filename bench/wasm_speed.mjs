// Latency of one in-between in Node through the npm package's API: the wasm engine (features +
// network + reconstruction, all in the core), the 'ort' backend (the network on ONNX Runtime
// Web's wasm backend, one thread; features and reconstruction in the core), and ONNX Runtime
// Web's network alone, at L = 5, 15, 30, 45. Each figure is a median over many runs, measured
// in ROUNDS rounds (default 3) that take turns with the others, and the median round is
// reported: a machine that is busy with something else disturbs one round more than all.
// Prints one JSON object (stdout) and a table (stderr).
//
//   node bench/wasm_speed.mjs [MODEL_BASENAME] [CLIP] [runs]     (build first: scripts/build wasm)
//
// MODEL_BASENAME.safetensors and .onnx: the shipped model by default, else the tiny fixture.
// As bench/engine_speed.cpp does, the clip is cut to the window so that one in-between is
// exactly one gap: keys 0-9 and 10 + L on a clip of 10 + L + 2 frames.
import fs from 'node:fs';
import path from 'node:path';
import { fileURLToPath } from 'node:url';
import * as ort from 'onnxruntime-web';

import { createSilk } from '../web/node.js';
import { ortBackend } from '../web/ort.js';

const root = path.resolve(path.dirname(fileURLToPath(import.meta.url)), '..');
const shipped = path.join(root, 'models/silk-small-bandai');
const [modelArg, clipArg, runsArg] = process.argv.slice(2);
const model = modelArg || (fs.existsSync(`${shipped}.safetensors`) ? shipped : path.join(root, 'models/fixtures/tiny'));
const clipFile = clipArg || path.join(root, 'samples/bandai/dataset-2_walk_normal_001.bvh');
const runs = Number(runsArg || 200);
const rounds = Number(process.env.ROUNDS || 3);

/** Median milliseconds of `runs` calls of f, after a warm-up (the wasm tiers up as it runs). */
async function medianMs(f) {
  for (let i = 0; i < Math.max(10, runs / 5); ++i) await f();
  const ms = [];
  for (let i = 0; i < runs; ++i) {
    const start = performance.now();
    await f();
    ms.push(performance.now() - start);
  }
  ms.sort((a, b) => a - b);
  return ms[Math.floor(runs / 2)];
}

/** The BVH text of the clip's first `count` frames. */
function firstFrames(text, count) {
  const lines = text.split(/\r?\n/);
  const at = lines.findIndex((l) => /^Frame Time:/.test(l.trim()));
  const header = lines.slice(0, at + 1).map((l) => (/^Frames:/.test(l.trim()) ? `Frames: ${count}` : l));
  return [...header, ...lines.slice(at + 1, at + 1 + count), ''].join('\n');
}

const modelBytes = fs.readFileSync(`${model}.safetensors`), onnxBytes = fs.readFileSync(`${model}.onnx`);
const wasm = await createSilk({ modelBytes });
const withOrt = await createSilk({ modelBytes, onnxBytes, backend: ortBackend });
ort.env.wasm.numThreads = 1;
const session = await ort.InferenceSession.create(onnxBytes, { executionProviders: ['wasm'] });
const text = fs.readFileSync(clipFile, 'utf8');

const out = {
  model: path.basename(model), preset: wasm.model.preset, runs, rounds, node: process.version,
  engines: { wasm: 'silk core (Emscripten, -O3 -msimd128)', ort: `onnxruntime-web ${ort.env.versions.web} (wasm, 1 thread)` },
  wasm_full_ms: {}, ort_full_ms: {}, ort_network_ms: {},
};
const lengths = [5, 15, 30, 45];
const figures = Object.keys(out).filter((k) => k.endsWith('_ms'));
const measured = Object.fromEntries(figures.map((k) => [k, Object.fromEntries(lengths.map((L) => [L, []]))]));
for (let round = 0; round < rounds; ++round) {
  for (const L of lengths) {
    const clip = wasm.parseBvh(firstFrames(text, 10 + L + 2), 'window.bvh');
    const keys = Int32Array.from([0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10 + L]);
    measured.wasm_full_ms[L].push(await medianMs(() => wasm.inbetweenSync(clip, keys).clip.dispose()));
    measured.ort_full_ms[L].push(await medianMs(async () => (await withOrt.inbetween(clip, keys)).clip.dispose()));
    const T = 10 + L + 1, dIn = wasm.model.dIn;
    const x = new ort.Tensor('float32', Float32Array.from({ length: T * dIn }, (_, i) => Math.sin(i)), [1, T, dIn]);
    measured.ort_network_ms[L].push(await medianMs(() => session.run({ [session.inputNames[0]]: x })));
    clip.dispose();
  }
}
const median = (values) => [...values].sort((a, b) => a - b)[Math.floor(values.length / 2)];
for (const k of figures) for (const L of lengths) out[k][L] = median(measured[k][L]);
console.log(JSON.stringify(out));
console.error(`one in-between, ${out.model} (${out.preset}), Node ${process.version}, median of ${runs} runs, median of ${rounds} rounds (ms)`);
console.error(`${'L'.padStart(4)} ${'wasm'.padStart(10)} ${'ort full'.padStart(10)} ${'ort net'.padStart(10)}`);
for (const L of lengths)
  console.error(`${String(L).padStart(4)} ${out.wasm_full_ms[L].toFixed(3).padStart(10)} ${out.ort_full_ms[L].toFixed(3).padStart(10)} ${out.ort_network_ms[L].toFixed(3).padStart(10)}`);
