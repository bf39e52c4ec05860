// A page of someone else's app: the published package as a bundler sees it (no 'silk-web/ort'
// import, so ONNX Runtime stays out). It in-betweens a sample with the shipped model and
// leaves what it found in window.result for tests/browser/bundle.test.mjs.
import { createSilk } from 'silk-web';

const out = document.getElementById('out');
try {
  const silk = await createSilk();
  const clip = silk.parseBvh(await (await fetch('./walk.bvh')).text(), 'walk.bvh');
  const keys = '0-9,40,70';
  const plan = silk.plan(clip, keys);
  const { clip: filled, filled: flags, gaps } = await silk.inbetween(clip, keys);
  const a = clip.globalPositions(), b = filled.globalPositions(), J = clip.skeleton.names.length;
  const same = (f) => a.subarray(f * J * 3, (f + 1) * J * 3).every((v, i) => Math.abs(v - b[f * J * 3 + i]) < 1e-6);
  const count = flags.reduce((s, v) => s + v, 0);
  window.result = {
    backend: silk.backend, preset: silk.model.preset, gaps, usable: plan.gaps.map((g) => g.usable), filled: count,
    moved: b.some((v, i) => Math.abs(v - a[i]) > 1e-3), keysKept: [0, 9, 40, 70].every(same),
  };
  out.textContent = `in-betweened ${count} frames in ${gaps.length} gaps`;
} catch (e) {
  window.result = { error: String(e?.message ?? e) };
  out.textContent = window.result.error;
}
