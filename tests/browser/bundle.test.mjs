// The npm package in an app of someone else's, as it would be published: `npm pack`, installed
// (offline, from npm's cache after `npm ci`) into a fresh Vite app; `tsc --noEmit` on a file
// that uses the whole API of silk.d.ts, ort.d.ts and gltf.d.ts; `vite build` without a warning, without
// Node's modules and without ONNX Runtime (the app does not import 'silk-web/ort'); and the
// built page, opened in Debian's Chromium, in-betweens a clip with the shipped model.
//
//   node --test tests/browser/bundle.test.mjs   (needs /usr/bin/chromium and web/dist: scripts/build wasm)
import assert from 'node:assert/strict';
import { execFileSync } from 'node:child_process';
import fs from 'node:fs';
import os from 'node:os';
import path from 'node:path';
import { after, before, test } from 'node:test';

import { chromium } from 'playwright-core';
import { build, createLogger, preview } from 'vite';

import { chromiumFlags, chromiumPath, root } from './browser.mjs';

const fixtures = path.join(root, 'tests/browser/bundle');
let dir, app;

function npm(args, cwd) {
  return execFileSync('npm', [...args, '--no-audit', '--no-fund', '--loglevel=error'], {
    cwd, encoding: 'utf8', stdio: ['ignore', 'pipe', 'pipe'],
    env: { ...process.env, ONNXRUNTIME_NODE_INSTALL_CUDA: 'skip' },
  });
}

before(() => {
  if (!fs.existsSync(path.join(root, 'web/dist/silk-core.wasm'))) throw new Error('web/dist/silk-core.wasm is missing: run scripts/build wasm');
  dir = fs.mkdtempSync(path.join(os.tmpdir(), 'silk-bundle-'));
  const [packed] = JSON.parse(npm(['pack', '--json', '--pack-destination', dir], root));
  app = path.join(dir, 'app');
  fs.cpSync(fixtures, app, { recursive: true });
  fs.writeFileSync(path.join(app, 'package.json'), JSON.stringify({ name: 'consumer', private: true, type: 'module' }));
  npm(['install', '--prefer-offline', path.join(dir, packed.filename)], app);  // as package.test.mjs does
  fs.mkdirSync(path.join(app, 'public'));
  fs.copyFileSync(path.join(root, 'samples/bandai/dataset-2_walk_normal_001.bvh'), path.join(app, 'public/walk.bvh'));
});

after(() => {
  if (dir) fs.rmSync(dir, { recursive: true, force: true });  // onnxruntime-web is 145 MB
});

test('tsc --noEmit: a consumer of the whole API type-checks against the packed declarations', () => {
  const tsc = path.join(root, 'node_modules/typescript/bin/tsc');
  try {
    execFileSync(process.execPath, [tsc, '--noEmit', '-p', app], { encoding: 'utf8', stdio: ['ignore', 'pipe', 'pipe'] });
  } catch (e) {
    assert.fail(`tsc found errors:\n${e.stdout}${e.stderr}`);
  }
});

test('vite build: no warning, no Node module, no ONNX Runtime; the page in-betweens a clip in Chromium', async (t) => {
  const warnings = [];
  const logger = createLogger('warn');
  logger.warn = (text) => warnings.push(text);
  logger.warnOnce = (text) => warnings.push(text);
  await build({ root: app, logLevel: 'warn', customLogger: logger, build: { outDir: 'dist', emptyOutDir: true } });
  assert.deepEqual(warnings, [], 'vite build warned');

  const files = fs.readdirSync(path.join(app, 'dist'), { recursive: true }).map(String);
  const shipped = files.map((f) => ({ f, size: fs.statSync(path.join(app, 'dist', f)).size }));
  assert.ok(!files.some((f) => /ort-wasm|onnxruntime/i.test(f)), `ONNX Runtime is not in the bundle: ${files.join(', ')}`);
  assert.ok(files.some((f) => /silk-core.*\.wasm$/.test(f)) && files.some((f) => /silk-small-bandai.*\.safetensors$/.test(f)),
    `the core's .wasm and the model are: ${files.join(', ')}`);
  const total = shipped.reduce((s, x) => s + x.size, 0);
  assert.ok(total < 8 * 1024 * 1024, `the bundle is ${total} bytes (ONNX Runtime's .wasm alone is 29 MB)`);
  for (const { f } of shipped.filter((x) => x.f.endsWith('.js')))
    assert.doesNotMatch(fs.readFileSync(path.join(app, 'dist', f), 'utf8'), /node:fs|fs\/promises/, `${f} names no Node module`);

  const server = await preview({ root: app, logLevel: 'silent', preview: { port: 0, host: '127.0.0.1', strictPort: false } });
  t.after(() => server.httpServer.close());
  const browser = await chromium.launch({ executablePath: chromiumPath, args: chromiumFlags, headless: true });
  t.after(() => browser.close());
  const page = await browser.newPage();
  const errors = [];
  page.on('pageerror', (e) => errors.push(e.message));
  page.on('requestfailed', (r) => errors.push(`${r.url()}: ${r.failure()?.errorText}`));
  await page.goto(server.resolvedUrls.local[0]);
  await page.waitForFunction(() => window.result, null, { timeout: 60_000 });
  const result = await page.evaluate(() => window.result);
  assert.equal(result.error, undefined, result.error);
  assert.equal(result.backend, 'wasm');
  assert.equal(result.preset, 'small');
  assert.deepEqual(result.gaps, [{ startKey: 9, target: 40, length: 30 }, { startKey: 40, target: 70, length: 29 }]);
  assert.deepEqual(result.usable, [true, true]);
  assert.equal(result.filled, 59);
  assert.ok(result.moved, 'SILK changed the gaps');
  assert.ok(result.keysKept, 'the keys are the take\'s');
  assert.equal(await page.textContent('#out'), 'in-betweened 59 frames in 2 gaps');
  assert.deepEqual(errors, []);
});
