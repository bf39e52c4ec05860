// Speed of the npm package in Chromium (headless, through playwright-core) and in Node:
//  - one in-between at L = 5, 15, 30, 45 on the shipped model, wasm engine (the core's own) and
//    ONNX Runtime Web (backend 'ort': its wasm backend, one thread, runs the network; the core
//    does the features and the reconstruction), median of RUNS runs after a warm-up;
//  - BVH parsing: the wasm core's parseBvh against three.js's BVHLoader on the same files (the
//    bundled samples and the Bandai Namco test takes when .data/ is unpacked), median time;
//  - in the app (web/app/) in Chromium: re-in-betweening a 30-frame gap after a key change,
//    from the change to the new pose on screen (target: 33 ms, one frame at 30 fps);
//  - in the app, a gizmo drag of the key after a 30-frame gap with the mouse, a pointer event
//    every 16 ms: for each event, the time until a frame showing it (or a later one) is drawn
//    (target: median 33 ms), and the longest the page's thread was blocked (the Long Tasks API
//    and a 10 ms timer; target: never over 100 ms).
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
async function measure({ createSilk, ortBackend, BVHLoader, modelBytes, onnxBytes, clipText, texts, runs, lengths }) {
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
  createSilk, ortBackend, BVHLoader, modelBytes: fs.readFileSync(`${model}.safetensors`), onnxBytes: fs.readFileSync(`${model}.onnx`),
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
  const { ortBackend } = await import('/web/ort.js');
  const { BVHLoader } = await import('/node_modules/three/examples/jsm/loaders/BVHLoader.js');
  const f = new Function(`return (${source})`)();
  return f({ createSilk, ortBackend, BVHLoader, ...args });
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

// The app: a drag of key 40 (after frames 0-9, the gap 10-39) with the gizmo's ground square,
// back and forth, by the mouse.
const drag = await measureDrag(page, Math.max(120, runs * 2));
await env.close();
const median = (xs) => [...xs].sort((a, b) => a - b)[Math.floor(xs.length / 2)];
const quantile = (xs, q) => [...xs].sort((a, b) => a - b)[Math.min(xs.length - 1, Math.floor(xs.length * q))];

async function measureDrag(page, events) {
  await page.evaluate(() => window.silkApp.setKeys('0-9,40'));
  await page.evaluate(() => window.silkApp.idle());
  const ruler = await page.evaluate((f) => {  // the ruler above frame 40
    const r = document.getElementById('timeline').getBoundingClientRect(), frames = window.silkApp.state().clip.frames;
    return { x: r.left + 8 + ((f + 0.5) / frames) * (r.width - 16), y: r.top + 10 };
  }, 40);
  await page.mouse.click(ruler.x, ruler.y);
  await page.evaluate(() => window.silkApp.idle());
  const s = await page.evaluate(() => window.silkApp.state());
  if (s.frame !== 40 || s.edit.gizmo !== 'move') throw new Error(`the gizmo is not on key 40: ${JSON.stringify(s.edit)}`);
  const from = await page.evaluate(() => window.silkApp.gizmoHandle('XZ'));
  if (!from) throw new Error('the gizmo shows no ground square');
  // For reference: the page drawing the same view every frame, nothing else (what a frame
  // costs this machine's WebGL, and whether drawing alone blocks the page's thread).
  const frames = await page.evaluate(async () => {
    const tasks = [], gaps = [];
    const observer = new PerformanceObserver((list) => { for (const e of list.getEntries()) tasks.push(e.duration); });
    observer.observe({ type: 'longtask' });
    let last = performance.now();
    await new Promise((resolve) => {
      let n = 0;
      const tick = () => {
        const now = performance.now();
        gaps.push(now - last);
        last = now;
        window.silkApp.viewer.requestRender();
        if (++n < 60) requestAnimationFrame(tick);
        else resolve();
      };
      requestAnimationFrame(tick);
    });
    await new Promise((resolve) => setTimeout(resolve, 300));
    observer.disconnect();
    return { frame_ms: gaps.sort((a, b) => a - b)[gaps.length >> 1], longest_task_ms: Math.max(0, ...tasks) };
  });
  await page.evaluate(() => {
    const p = (window.__probe = { longest: 0, gap: 0, last: performance.now() });
    p.observer = new PerformanceObserver((list) => {
      for (const e of list.getEntries()) p.longest = Math.max(p.longest, e.duration);
    });
    p.observer.observe({ type: 'longtask' });
    p.timer = setInterval(() => {
      const now = performance.now();
      p.gap = Math.max(p.gap, now - p.last);
      p.last = now;
    }, 10);
    window.silkApp.takeTimings();
  });
  await page.mouse.move(from.x, from.y);
  await page.mouse.down();
  const started = Date.now();
  for (let i = 1; i <= events; ++i) {
    const t = i / events * 4 * Math.PI;  // two times out and back
    await page.mouse.move(from.x + 120 * Math.sin(t), from.y + 30 * Math.sin(t / 2));
    await page.waitForTimeout(16);
  }
  const seconds = (Date.now() - started) / 1000;
  await page.mouse.up();
  await page.evaluate(() => window.silkApp.idle());
  await page.waitForTimeout(300);  // a last long task is reported late
  const seen = await page.evaluate(() => {
    const p = window.__probe;
    p.observer.disconnect();
    clearInterval(p.timer);
    return { longest: p.longest, gap: p.gap, timings: window.silkApp.takeTimings(), result: window.silkApp.state().result };
  });
  if (seen.result.gaps.length !== 1 || seen.result.gaps[0].length !== 30) throw new Error(`the drag did not in-between one 30-frame gap: ${JSON.stringify(seen.result.gaps)}`);
  if (seen.timings.length < events / 2) throw new Error(`only ${seen.timings.length} of ${events} drag events reached the screen`);
  return { events, shown: seen.timings.length, events_per_s: events / seconds, timings: seen.timings, longest_task_ms: seen.longest, longest_timer_gap_ms: seen.gap, frames };
}

const out = {
  model: 'silk-small-bandai', runs, node: process.version, chromium: chromiumVersion,
  node_results: node, chromium_results: browser,
  app_30_gap: { end_to_end_ms: median(app), worker_ms: median(worker), runs: app.length, target_ms: 33 },
  app_drag_30_gap: {
    event_to_screen_ms: median(drag.timings), p90_ms: quantile(drag.timings, 0.9), max_ms: Math.max(...drag.timings),
    events: drag.events, shown: drag.shown, events_per_s: drag.events_per_s, target_ms: 33,
    longest_task_ms: drag.longest_task_ms, longest_timer_gap_ms: drag.longest_timer_gap_ms, blocking_target_ms: 100,
    drawing_only: drag.frames,
  },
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
const d = out.app_drag_30_gap;
console.error(`app in Chromium: a gizmo drag re-in-betweening a 30-frame gap, ${d.events} pointer events (${d.events_per_s.toFixed(0)}/s): ` +
  `event to screen ${d.event_to_screen_ms.toFixed(1)} ms median, ${d.p90_ms.toFixed(1)} ms p90, ${d.max_ms.toFixed(1)} ms max (target: median 33 ms); ` +
  `the page's thread blocked at most ${d.longest_task_ms.toFixed(0)} ms (long tasks), ${d.longest_timer_gap_ms.toFixed(0)} ms between 10 ms timer ticks (target 100 ms); ` +
  `drawing alone, every frame: ${d.drawing_only.frame_ms.toFixed(1)} ms a frame, longest task ${d.drawing_only.longest_task_ms.toFixed(0)} ms`);
