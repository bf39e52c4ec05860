// The npm package as a user gets it: `npm pack` gives a tarball with the API, the wasm module
// and the model, which installs into an empty folder without the network (npm's cache holds
// its one dependency, onnxruntime-web, after `npm ci`) and works from plain Node: a Bandai
// Namco sample in-betweened with interp and with SILK, on both backends, and a CMU take at
// 120 fps (the shared data, SILK_SHARED_DATA) mapped and in-betweened by SILK on both;
// 'silk-web/gltf' refuses to write a .glb without three.js (an optional peer dependency, not
// installed with the package) and writes one once three.js is installed beside it.
// Needs `scripts/build wasm` (web/dist/).
import assert from 'node:assert/strict';
import { execFileSync } from 'node:child_process';
import fs from 'node:fs';
import path from 'node:path';
import { test } from 'node:test';

import { readGlb } from './glb.mjs';
import { root, sharedData, shippedModel, tempDir } from './support.mjs';

// The shipped model when it is in the package; else the tiny fixture, handed over as bytes.
const shipped = fs.existsSync(`${shippedModel}.safetensors`) && fs.existsSync(`${shippedModel}.onnx`);
const fixture = path.join(root, 'models/fixtures/tiny');

function npm(args, cwd) {
  return execFileSync('npm', [...args, '--no-audit', '--no-fund', '--loglevel=error'], {
    cwd, encoding: 'utf8', stdio: ['ignore', 'pipe', 'pipe'],
    env: { ...process.env, ONNXRUNTIME_NODE_INSTALL_CUDA: 'skip' },
  });
}

// What the user's program does, in a folder of its own.
const program = `
import fs from 'node:fs';
import { createSilk } from 'silk-web';
import { ortBackend } from 'silk-web/ort';

const [clipFile, otherRig, model] = process.argv.slice(2);
const options = model ? { modelBytes: fs.readFileSync(model + '.safetensors') } : {};
const silk = await createSilk(options);
const ort = await createSilk({ ...options, backend: ortBackend, ...(model && { onnxBytes: fs.readFileSync(model + '.onnx') }) });
const clip = silk.parseBvh(fs.readFileSync(clipFile, 'utf8'), 'walk.bvh');
const interp = await silk.inbetween(clip, '0-9,40,70', { method: 'interp' });
const viaWasm = await silk.inbetween(clip, '0-9,40,70');
const viaOrt = await ort.inbetween(clip, '0-9,40,70');
let error = null;
try { silk.parseBvh('HIERARCHY\\n', 'bad.bvh'); } catch (e) { error = e instanceof Error && e.message; }
const a = viaWasm.clip.globalPositions(), b = viaOrt.clip.globalPositions();
const other = silk.parseBvh(fs.readFileSync(otherRig, 'utf8'), 'other.bvh');
const otherKeys = silk.limitsFor(other).context;
const otherRuns = [await silk.inbetween(other, [0, otherKeys, 3 * otherKeys]), await ort.inbetween(other, [0, otherKeys, 3 * otherKeys])];
console.log(JSON.stringify({
  frames: clip.frames, joints: clip.skeleton.names.length, profile: clip.profile.name, preset: silk.model.preset,
  interpGaps: interp.gaps, silkGaps: viaWasm.gaps, filled: viaWasm.filled.reduce((s, v) => s + v, 0),
  moved: a.some((v, i) => Math.abs(v - clip.globalPositions()[i]) > 1e-3),
  ortDifference: a.reduce((w, v, i) => Math.max(w, Math.abs(v - b[i]) / Math.max(1, Math.abs(v))), 0),
  bvhLines: viaWasm.clip.toBvh().split('\\n').length, error,
  otherThigh: other.mapping.joints['left thigh'], otherRetargeting: otherRuns.map((r) => r.retargeting),
  otherFinite: otherRuns.every((r) => r.clip.globalPositions().every(Number.isFinite)),
}));
`;

test('npm pack gives a tarball that installs into an empty folder and runs from plain Node', async (t) => {
  const dir = tempDir();
  t.after(() => fs.rmSync(dir, { recursive: true, force: true }));  // onnxruntime-web is 145 MB
  const [packed] = JSON.parse(npm(['pack', '--json', '--pack-destination', dir], root));
  const files = packed.files.map((f) => f.path).sort();
  for (const f of ['package.json', 'web/silk.js', 'web/silk.d.ts', 'web/dist/silk-core.mjs', 'web/dist/silk-core.wasm'])
    assert.ok(files.includes(f), `the package has ${f}`);
  if (shipped) assert.ok(files.includes('models/silk-small-bandai.safetensors') && files.includes('models/silk-small-bandai.onnx'));
  for (const f of files) assert.match(f, /^(web\/|models\/silk-small-bandai\.|package\.json$|README\.md$|LICENSE$)/, `${f} belongs in the package`);
  assert.ok(files.includes('LICENSE'), 'the package carries its licence (the code MIT, the model CC BY-NC 4.0)');
  assert.equal(JSON.parse(fs.readFileSync(path.join(root, 'package.json'), 'utf8')).license, '(MIT AND CC-BY-NC-4.0)');

  const app = path.join(dir, 'app');
  fs.mkdirSync(app);
  fs.writeFileSync(path.join(app, 'package.json'), JSON.stringify({ name: 'app', private: true, type: 'module' }));
  // From npm's cache where it can: `npm ci` left the dependencies' tarballs there, but npm 11
  // resolves a package without a lockfile from full packuments, which `npm ci` never fetches.
  npm(['install', '--prefer-offline', path.join(dir, packed.filename)], app);
  fs.writeFileSync(path.join(app, 'use.mjs'), program);
  // A rig of its own at 120 fps goes through the mapping and the resampling.
  const args = [path.join(root, 'samples/bandai/dataset-2_walk_normal_001.bvh'), path.join(sharedData, 'cmu/131_01.bvh'),
    ...(shipped ? [] : [fixture])];
  const out = JSON.parse(execFileSync(process.execPath, ['use.mjs', ...args], { cwd: app, encoding: 'utf8' }));

  assert.equal(out.frames, 273);
  assert.equal(out.joints, 22);
  assert.equal(out.profile, 'bandai-namco');
  assert.equal(out.preset, shipped ? 'small' : 'tiny');
  const gaps = [{ startKey: 9, target: 40, length: 30 }, { startKey: 40, target: 70, length: 29 }];
  assert.deepEqual(out.interpGaps, gaps);
  assert.deepEqual(out.silkGaps, gaps);
  assert.equal(out.filled, 59);
  assert.ok(out.moved, 'SILK changed the gaps');
  assert.ok(out.ortDifference <= 1e-4, `ONNX Runtime Web vs the wasm engine: ${out.ortDifference}`);
  assert.equal(out.bvhLines, fs.readFileSync(args[0], 'utf8').split('\n').length);
  assert.equal(out.error, "bad.bvh:1: expected 'ROOT' after HIERARCHY, found end of file");
  assert.equal(out.otherThigh, 'LeftHip');
  for (const line of out.otherRetargeting) assert.match(line, /^retargeted onto the model's skeleton \(scale [\d.]+\), resampled from 120 fps to 30$/);
  assert.ok(out.otherFinite);

  // glTF: three.js is not installed with the package; toGlb says so, and works once it is.
  fs.writeFileSync(path.join(app, 'glb.mjs'), glbProgram);
  const glbFile = path.join(dir, 'out.glb');
  const writeGlb = () => execFileSync(process.execPath, ['glb.mjs', args[0], glbFile], { cwd: app, encoding: 'utf8', stdio: ['ignore', 'pipe', 'pipe'] });
  assert.ok(!fs.existsSync(path.join(app, 'node_modules/three')), 'three.js is an optional peer dependency: not installed with the package');
  assert.match(writeGlb(), /^refused: toGlb needs three\.js, an optional peer dependency of silk-web \(npm install three\): /);
  // This project's own copy of three.js, from a folder: npm's cache need not hold it.
  npm(['install', '--offline', path.join(root, 'node_modules/three')], app);
  assert.equal(writeGlb().trim(), 'written');
  const bytes = fs.readFileSync(glbFile);
  const file = await readGlb(bytes.buffer.slice(bytes.byteOffset, bytes.byteOffset + bytes.byteLength), 1 / 30);
  assert.equal(file.frames, 273);
  assert.equal(file.nodes.length, 22);
});

// Writes a sample as .glb through the installed package's 'silk-web/gltf'.
const glbProgram = `
import fs from 'node:fs';
import { createSilk } from 'silk-web';
import { toGlb } from 'silk-web/gltf';

const [clipFile, out] = process.argv.slice(2);
const silk = await createSilk({ modelBytes: null });
const clip = silk.parseBvh(fs.readFileSync(clipFile, 'utf8'), 'walk.bvh');
try {
  fs.writeFileSync(out, new Uint8Array(await toGlb(clip)));
  console.log('written');
} catch (e) {
  console.log('refused: ' + e.message);
}
`;
