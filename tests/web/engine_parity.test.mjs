// The C++ engine, ONNX Runtime (onnxruntime-node) and PyTorch agree on the same network input.
import assert from 'node:assert/strict';
import fs from 'node:fs';
import path from 'node:path';
import { test } from 'node:test';
import * as ort from 'onnxruntime-node';

import { normals, root, shippedModel, silk, tempDir } from './support.mjs';

const TOLERANCE = 1e-4;

async function ortRun(onnxPath, rows, dIn) {
  const session = await ort.InferenceSession.create(onnxPath, { intraOpNumThreads: 1, interOpNumThreads: 1 });
  const x = Float32Array.from(rows.flat());
  const result = await session.run({ tokens: new ort.Tensor('float32', x, [1, rows.length, dIn]) });
  return result.output.data;
}

function cppRun(modelPath, rows) {
  const file = path.join(tempDir(), 'tokens.json');
  fs.writeFileSync(file, JSON.stringify({ tokens: rows }));
  return JSON.parse(silk('forward', '--model', modelPath, '--tokens', file)).output.flat();
}

function maxDifference(a, b) {
  assert.equal(a.length, b.length);
  let worst = 0;
  for (let i = 0; i < a.length; ++i) worst = Math.max(worst, Math.abs(a[i] - b[i]));
  return worst;
}

test('tiny fixture: ONNX Runtime and the C++ engine both match PyTorch, and each other', async () => {
  const dir = path.join(root, 'models/fixtures');
  const io = JSON.parse(fs.readFileSync(path.join(dir, 'tiny_io.json'), 'utf8'));
  assert.ok(io.cases.length >= 4);
  for (const c of io.cases) {
    const expected = c.output.flat();
    const fromOrt = await ortRun(path.join(dir, 'tiny.onnx'), c.input, io.d_in);
    const fromCpp = cppRun(path.join(dir, 'tiny.safetensors'), c.input);
    assert.ok(maxDifference(fromOrt, expected) <= TOLERANCE, `ORT vs PyTorch at ${c.tokens} tokens`);
    assert.ok(maxDifference(fromCpp, expected) <= TOLERANCE, `C++ vs PyTorch at ${c.tokens} tokens`);
    assert.ok(maxDifference(fromCpp, fromOrt) <= TOLERANCE, `C++ vs ORT at ${c.tokens} tokens`);
  }
});

test('shipped model: the C++ engine matches ONNX Runtime on the same .onnx at every benchmark length', async () => {
  const safetensors = `${shippedModel}.safetensors`, onnx = `${shippedModel}.onnx`;
  assert.ok(fs.existsSync(safetensors) && fs.existsSync(onnx), 'the shipped model and its .onnx are committed');
  const next = normals(7);
  for (const missing of [5, 15, 30, 45]) {
    const T = 10 + missing + 1;
    // Normalised tokens as the network sees them: known frames ~N(0, 1), missing frames 0.
    const rows = Array.from({ length: T }, (_, t) =>
      Array.from({ length: 404 }, () => (t >= 10 && t < 10 + missing ? 0 : next())));
    const fromOrt = await ortRun(onnx, rows, 404);
    const fromCpp = cppRun(safetensors, rows);
    const worst = maxDifference(fromCpp, fromOrt);
    assert.ok(worst <= TOLERANCE, `C++ vs ORT at L = ${missing}: ${worst}`);
  }
});
