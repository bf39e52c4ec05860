// ONNX Runtime (onnxruntime-node, CPU, one thread) on the same .onnx: the network alone at
// L = 5, 15, 30, 45, median over many runs. Prints one JSON object (see bench/engine-speed).
//
//   node bench/engine_speed_ort.mjs M.onnx [runs]
import * as ort from 'onnxruntime-node';

const [model, runsText] = process.argv.slice(2);
const runs = Number(runsText ?? 200);
const session = await ort.InferenceSession.create(model, {
  intraOpNumThreads: 1, interOpNumThreads: 1, executionMode: 'sequential', graphOptimizationLevel: 'all',
});
const dIn = 404;
const out = { engine: `ONNX Runtime ${ort.env.versions.common} (node, cpu)`, threads: 1, network_ms: {} };
for (const L of [5, 15, 30, 45]) {
  const T = 10 + L + 1;
  const x = new ort.Tensor('float32', Float32Array.from({ length: T * dIn }, (_, i) => Math.sin(i)), [1, T, dIn]);
  for (let i = 0; i < Math.max(5, runs / 10); ++i) await session.run({ tokens: x });
  const ms = [];
  for (let i = 0; i < runs; ++i) {
    const start = process.hrtime.bigint();
    await session.run({ tokens: x });
    ms.push(Number(process.hrtime.bigint() - start) / 1e6);
  }
  ms.sort((a, b) => a - b);
  out.network_ms[L] = ms[Math.floor(runs / 2)];
}
out.peak_rss_mib = process.resourceUsage().maxRSS / 1024;
console.log(JSON.stringify(out));
