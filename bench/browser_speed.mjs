// Speed of the npm package in Chromium (headless, through playwright-core) and in Node:
//  - one in-between at L = 5, 15, 30, 45 on the shipped model, wasm engine (the core's own) and
//    ONNX Runtime Web (backend 'ort': its wasm backend, one thread, runs the network; the core
//    does the features and the reconstruction), median of RUNS runs after a warm-up;
//  - BVH parsing: the wasm core's parseBvh against three.js's BVHLoader on the same files (the
//    bundled samples and the Bandai Namco test takes when .data/ is unpacked), median time;
//  - in the app (web/app/) in Chromium: re-in-betweening a 30-frame gap after a key change,
//    from the change to the new pose on screen (target: 33 ms, one frame at 30 fps).
// Prints one JSON object (stdout) and tables with the ratios (stderr).
//
//   node bench/browser_speed.mjs [runs]        (build first: scripts/build wasm)
//
// It measures whatever web/dist/ holds. The clip is cut to the window as bench/wasm_speed.mjs
// does: keys 0-9 and 10 + L on a clip of 10 + L + 2 frames.
import fs from 'node:fs';
import path from 'node:path';
import { fileURLToPath } from 'node:url';
import { BVHLoader } from 'three/examples/jsm/loaders/BVHLoader.js';

import { createSilk } from '../web/node.js';
import { ortBackend } from '../web/ort.js';
import { open, openApp } from '../tests/browser/browser.mjs';

const root = path.resolve(path.dirname(fileURLToPath(import.meta.url)), '..');
const runs = Number(process.argv[2] || process.env.RUNS || 60);
const model = path.join(root, 'models/silk-small-bandai');
const clipFile = path.join(root, 'samples/bandai/dataset-2_walk_normal_001.bvh');
const testTakes = path.join(root, '.data/bandai/Bandai-Namco-Research-Motiondataset-2/data');

// The BVH files to parse: the samples, and up to 6 test takes (IDs 001, 011, ...: ID ≡ 1 mod 10).
const parseFiles = fs.readdirSync(path.join(root, 'samples/bandai')).filter((f) => f.endsWith('.bvh')).map((f) => path.join(root, 'samples/bandai', f));
if (fs.existsSync(testTakes))
  parseFiles.push(...fs.readdirSync(testTakes).filter((f) => /^dataset-2_walk_normal_0[0-4]1\.bvh$|^dataset-2_run_normal_0[0-4]1\.bvh$/.test(f)).slice(0, 6).map((f) => path.join(testTakes, f)));

/**
 * The measurements, the same code in Node and in the page (it is sent there as text: it must
 * not use anything from outside but its arguments).
 */
async function measure({ createSilk, BVHLoader, modelBytes, onnxBytes, clipText, texts, runs, lengths }) {
  const median = (xs) => [...xs].sort((a, b) => a - b)[Math.floor(xs.length / 2)];
  async function medianMs(f, n = runs) {
    for (let i = 0; i < Math.max(5, n / 5); ++i) await f();
    const ms = [];
    for (let i = 0; i < n; ++i) {
      const t = performance.now();
      await f();
      ms.push(performance.now() - t);
    }
    return median(ms);
  }
  const firstFrames = (text, count) => {
    const lines = text.split(/\r?\n/);
    const at = lines.findIndex((l) => /^Frame Time:/.test(l.trim()));
    const header = lines.slice(0, at + 1).map((l) => (/^Frames:/.test(l.trim()) ? `Frames: ${count}` : l));
    return [...header, ...lines.slice(at + 1, at + 1 + count), ''].join('\n');
  };
  const wasm = await createSilk(modelBytes ? { modelBytes } : {});
  const ort = await createSilk({ ...(modelBytes ? { modelBytes, onnxBytes } : {}), backend: ortBackend });
  const out = { wasm_ms: {}, ort_ms: {}, parse: {} };
  for (const L of lengths) {
    const clip = wasm.parseBvh(firstFrames(clipText, 10 + L + 2), 'window.bvh');
    const keys = Int32Array.from([0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10 + L]);
    out.wasm_ms[L] = await medianMs(() => wasm.inbetweenSync(clip, keys).clip.dispose());
    out.ort_ms[L] = await medianMs(async () => (await ort.inbetween(clip, keys)).clip.dispose());
    clip.dispose();
  }
  const bytes = texts.reduce((n, t) => n + t.length, 0);
  const loader = new BVHLoader();
  const parseRuns = Math.max(5, Math.round(runs / 4));
  out.parse.files = texts.length;
  out.parse.mb = bytes / 1e6;
  out.parse.wasm_ms = await medianMs(() => texts.forEach((t) => wasm.parseBvh(t, 'x.bvh').dispose()), parseRuns);
  out.parse.three_ms = await medianMs(() => texts.forEach((t) => loader.parse(t)), parseRuns);
  wasm.dispose();
  ort.dispose();
  return out;
}

const lengths = [5, 15, 30, 45];
const texts = parseFiles.map((f) => fs.readFileSync(f, 'utf8'));
const clipText = fs.readFileSync(clipFile, 'utf8');

// Node.
const node = await measure({
  createSilk, BVHLoader, modelBytes: fs.readFileSync(`${model}.safetensors`), onnxBytes: fs.readFileSync(`${model}.onnx`),
  clipText, texts, runs, lengths,
});

// Chromium: a page of the app's server with an import map for three and onnxruntime-web.
const env = await open();
const chromiumVersion = env.browser.version();
const page = env.page;
const benchUrl = `${env.origin}/web/__bench__.html`;
await page.route(benchUrl, (route) => route.fulfill({
  contentType: 'text/html',
  body: `<!doctype html><meta charset="utf-8"><script type="importmap">{ "imports": {
    "three": "/node_modules/three/build/three.module.js", "three/addons/": "/node_modules/three/examples/jsm/",
    "onnxruntime-web": "/node_modules/onnxruntime-web/dist/ort.bundle.min.mjs" } }</script><p>bench</p>`,
}));
await page.goto(benchUrl);
const browser = await page.evaluate(async ({ source, args }) => {
  const { createSilk } = await import('/web/silk.js');
  const { BVHLoader } = await import('/node_modules/three/examples/jsm/loaders/BVHLoader.js');
  const f = new Function(`return (${source})`)();
  return f({ createSilk, BVHLoader, ...args });
}, { source: measure.toString(), args: { clipText, texts, runs, lengths } });

// The app: re-in-betweening one 30-frame gap after a key change (two key sets taking turns).
await openApp(page, env.url);
const app = [], worker = [];
for (let i = 0; i < Math.max(20, Math.round(runs / 2)) + 3; ++i) {
  await page.evaluate((keys) => window.silkApp.setKeys(keys), i % 2 ? '0-9,40' : '1-10,41');
  await page.evaluate(() => window.silkApp.idle());
  const r = (await page.evaluate(() => window.silkApp.state())).result;
  if (r.gaps.length !== 1 || r.gaps[0].length !== 30) throw new Error(`the app did not in-between one 30-frame gap: ${JSON.stringify(r.gaps)}`);
  if (i >= 3) app.push(r.endToEndMs), worker.push(r.ms);
}
await env.close();
const median = (xs) => [...xs].sort((a, b) => a - b)[Math.floor(xs.length / 2)];

const out = {
  model: 'silk-small-bandai', runs, node: process.version, chromium: chromiumVersion,
  node_results: node, chromium_results: browser,
  app_30_gap: { end_to_end_ms: median(app), worker_ms: median(worker), runs: app.length, target_ms: 33 },
};
console.log(JSON.stringify(out));
const f = (x) => x.toFixed(2).padStart(9);
console.error(`one in-between, shipped model, median of ${runs} runs (ms); ort = ONNX Runtime Web (wasm, 1 thread) for the network`);
console.error(`${'L'.padStart(4)} ${'node wasm'.padStart(9)} ${'node ort'.padStart(9)} ${'ort/wasm'.padStart(9)} ${'chr wasm'.padStart(9)} ${'chr ort'.padStart(9)} ${'ort/wasm'.padStart(9)}`);
for (const L of lengths)
  console.error(`${String(L).padStart(4)} ${f(node.wasm_ms[L])} ${f(node.ort_ms[L])} ${f(node.ort_ms[L] / node.wasm_ms[L])} ${f(browser.wasm_ms[L])} ${f(browser.ort_ms[L])} ${f(browser.ort_ms[L] / browser.wasm_ms[L])}`);
console.error(`BVH parsing, ${node.parse.files} files, ${node.parse.mb.toFixed(2)} MB (median ms for all; MB/s):`);
for (const [name, r] of [['node', node.parse], ['chromium', browser.parse]])
  console.error(`  ${name.padEnd(9)} wasm core ${r.wasm_ms.toFixed(1)} ms (${(r.mb / r.wasm_ms * 1000).toFixed(1)} MB/s), three BVHLoader ${r.three_ms.toFixed(1)} ms (${(r.mb / r.three_ms * 1000).toFixed(1)} MB/s): BVHLoader/core = ${(r.three_ms / r.wasm_ms).toFixed(2)}`);
console.error(`app in Chromium: re-in-betweening a 30-frame gap, key change to screen: ${out.app_30_gap.end_to_end_ms.toFixed(1)} ms median (worker ${out.app_30_gap.worker_ms.toFixed(1)} ms; target 33 ms)`);
