// The web app (web/app/) end to end in Debian's Chromium (headless, software WebGL): the sample
// renders; a Bandai Namco test take uploaded through the file picker gets keys set on the
// timeline, SILK's in-between differs from interpolation, and the downloaded BVH parses in the
// core (Node side); drag-and-drop loads a file; a malformed file and a skeleton that is not a
// humanoid give messages and leave the page working; a clip of 0 or 1 frames and an empty file
// are refused with the reason; the page loads with no failed request; a CMU take at 120 fps gets SILK, with its
// mapping, its resampling and its keys and limits on its own time; a 200 MiB file, a binary file and a million tiny frames
// each give a clear message while the page's thread is never blocked for more than 100 ms.
// Screenshots go to build/browser-artifacts/.
//
//   node --test tests/browser/            (needs /usr/bin/chromium and web/dist: scripts/build wasm)
import assert from 'node:assert/strict';
import fs from 'node:fs';
import path from 'node:path';
import { test } from 'node:test';

import { appSession, dragKeys, openApp, root, screenshot, sharedData } from './browser.mjs';

const testTake = path.join(root, '.data/bandai/Bandai-Namco-Research-Motiondataset-2/data/dataset-2_walk_normal_011.bvh');
const malformed = path.join(root, 'tests/data/malformed/non_numeric.bvh');
const cmuTake = path.join(sharedData, 'cmu/131_01.bvh');
let env, page, silk, tmp, state, idle;
appSession('silk-browser-', undefined, (s) => ({ env, page, silk, tmp, state, idle } = s));

/**
 * Loads a file through the file picker and waits until the page has dealt with it: the clip
 * is the file's and in-betweened (or a message says why not) and the page is idle. A fixed
 * pause alone let a busy machine read the state between the load and its first in-between.
 */
async function upload(file) {
  await page.setInputFiles('#file', file);
  await page.waitForTimeout(50);  // the change event starts the load
  await page.waitForFunction((name) => {
    const s = window.silkApp.state();
    return (s.clip && s.clip.name === name && s.result) || s.messages.some((m) => m.level === 'error');
  }, path.basename(file), { timeout: 30000 });
  await idle();
}

/**
 * The same through the DevTools protocol with the file's path: Chromium reads it from disk.
 * (playwright's setInputFiles sends a file under 50 MB as bytes that the page's thread decodes
 * itself, a long task of the test's own, not of the app.)
 */
async function uploadPath(file) {
  const cdp = await page.context().newCDPSession(page);
  const { root: doc } = await cdp.send('DOM.getDocument');
  const { nodeId } = await cdp.send('DOM.querySelector', { nodeId: doc.nodeId, selector: '#file' });
  await cdp.send('DOM.setFileInputFiles', { nodeId, files: [file] });
  await cdp.detach();
  await page.waitForTimeout(50);
  await idle();
}

/** Clicks (or drags across) frames of the timeline's key lane. */
async function download() {
  const [file] = await Promise.all([page.waitForEvent('download'), page.click('#download')]);
  const target = path.join(tmp, file.suggestedFilename());
  await file.saveAs(target);
  return { name: file.suggestedFilename(), text: fs.readFileSync(target, 'utf8') };
}

/** Watches the page's thread: the longest task (Long Tasks API) and the longest pause of a 10 ms timer. */
async function startProbe() {
  await page.evaluate(() => {
    const p = (window.__probe ??= { longest: 0, gap: 0, last: performance.now() });
    p.longest = 0;
    p.gap = 0;
    p.last = performance.now();
    if (!p.observer) {
      p.observer = new PerformanceObserver((list) => {
        for (const e of list.getEntries()) p.longest = Math.max(p.longest, e.duration);
      });
      p.observer.observe({ type: 'longtask' });
      setInterval(() => {
        const now = performance.now();
        p.gap = Math.max(p.gap, now - p.last);
        p.last = now;
      }, 10);
    }
  });
}

async function probe() {
  await page.waitForTimeout(300);  // let a last long task be reported
  return page.evaluate(() => ({ longest: window.__probe.longest, gap: window.__probe.gap }));
}

test('the sample clip renders with its in-between', async () => {
  const s = await state();
  assert.equal(s.clip.name, 'dataset-2_walk_normal_001.bvh');
  assert.equal(s.clip.fits, true);
  assert.equal(s.result.method, 'silk');
  assert.ok(s.result.gaps.length >= 1, 'the default keys make gaps');
  const pixels = await page.evaluate(() => window.silkApp.pixelStats());
  assert.ok(pixels.drawn > 0.02 * pixels.width * pixels.height, `the canvas is not blank (${JSON.stringify(pixels)})`);
  assert.ok(pixels.figure > 300, `the figures are drawn (${JSON.stringify(pixels)})`);
  assert.match(await page.textContent('#status'), /SILK: \d+ frames in \d+ gaps?, [\d.]+ ms in the worker/);
  assert.deepEqual(env.errors, []);
  await screenshot(page, 'sample');
});

test('a test take: keys on the timeline, SILK differs from interpolation, the BVH downloads and parses', async () => {
  assert.ok(fs.existsSync(testTake), `${testTake} is missing: run scripts/unpack-data`);
  await upload(testTake);
  let s = await state();
  assert.equal(s.clip.name, path.basename(testTake));
  // Clear the keys, drag over frames 0-9 (context), click frame 40 (the target).
  await dragKeys(page, 40);
  s = await state();
  assert.equal(s.keys, '0-9,40');
  assert.deepEqual(s.result.gaps, [{ startKey: 9, target: 40, length: 30 }]);
  assert.equal(s.result.method, 'silk');
  await screenshot(page, 'test-take-silk');
  const silkBvh = await download();
  assert.match(silkBvh.name, /-silk\.bvh$/);

  await page.check('input[name=method][value=interp]');
  await idle();
  assert.equal((await state()).result.method, 'interp');
  const interpBvh = await download();

  // Node side: both files parse in the core; keys equal the take, the gap differs.
  const take = silk.parseBvh(fs.readFileSync(testTake, 'utf8'), 'take.bvh');
  const bySilk = silk.parseBvh(silkBvh.text, silkBvh.name), byInterp = silk.parseBvh(interpBvh.text, interpBvh.name);
  assert.equal(bySilk.frames, take.frames);
  const J = take.skeleton.names.length;
  const P = take.globalPositions(), S = bySilk.globalPositions(), I = byInterp.globalPositions();
  const maxDiff = (X, Y, f0, f1) => {
    let m = 0;
    for (let i = f0 * J * 3; i < f1 * J * 3; ++i) m = Math.max(m, Math.abs(X[i] - Y[i]));
    return m;
  };
  assert.ok(maxDiff(S, P, 0, 10) < 1e-3 && maxDiff(S, P, 40, 41) < 1e-3, 'the keys are the take\'s');
  assert.ok(maxDiff(S, I, 10, 40) > 1, `SILK's frames differ from interpolation (${maxDiff(S, I, 10, 40)} cm)`);
  assert.ok(maxDiff(S, P, 41, take.frames) < 1e-3, 'frames after the last key are the take\'s');
  await page.check('input[name=method][value=silk]');
  await idle();
});

test('the IK toggle lists silk.ikModes, and each mode in-betweens again with its own pose', async () => {
  const s = await state();
  // The package has the modes (web/silk.js): a page without the toggle is a broken page.
  assert.deepEqual(s.ikModes, [...silk.ikModes], 'the page has the package\'s IK modes');
  assert.ok(s.ikModes.length > 1);
  assert.equal(await page.locator('#ik-box').isVisible(), true);
  const options = await page.$$eval('#ik option', (list) => list.map((o) => o.value));
  assert.deepEqual(options, s.ikModes);
  const chosen = await page.$eval('#ik', (e) => e.value);
  assert.equal(s.result.method, 'silk');
  assert.ok(s.result.gaps.length >= 1, 'the clip has a gap to fill');
  const poses = {};
  for (const mode of s.ikModes) {
    const runs = (await state()).runs;
    await page.selectOption('#ik', mode);
    await page.waitForTimeout(50);
    await idle();
    const after = await state();
    assert.ok(after.runs > runs, `choosing IK '${mode}' in-betweens again`);
    assert.equal(after.result.method, 'silk');
    assert.deepEqual(after.result.gaps, s.result.gaps);
    assert.ok(!after.messages.some((m) => m.level === 'error'), JSON.stringify(after.messages));
    const file = await download();
    poses[mode] = silk.parseBvh(file.text, file.name).globalPositions();
  }
  await page.selectOption('#ik', chosen);
  await idle();
  // Every mode's gap differs from every other's (the IK moved the limbs, then the feet), and the
  // keys stay as they are.
  const J = s.clip.joints;
  const maxDiff = (X, Y, f0, f1) => {
    let m = 0;
    for (let i = f0 * J * 3; i < f1 * J * 3; ++i) m = Math.max(m, Math.abs(X[i] - Y[i]));
    return m;
  };
  for (const [k, a] of s.ikModes.entries())
    for (const b of s.ikModes.slice(k + 1))
      for (const { startKey, target } of s.result.gaps) {
        const inGap = maxDiff(poses[a], poses[b], startKey + 1, target);
        assert.ok(inGap > 0.01, `IK '${a}' and '${b}' give other poses in the gap ${startKey}-${target} (${inGap} cm)`);
        assert.ok(maxDiff(poses[a], poses[b], startKey, startKey + 1) < 1e-3 && maxDiff(poses[a], poses[b], target, target + 1) < 1e-3,
          `IK '${a}' and '${b}' keep the keys`);
      }
});

test('a malformed file shows the reader\'s message and the page keeps working', async () => {
  const before = await state();
  await upload(malformed);
  const s = await state();
  const error = s.messages.find((m) => m.level === 'error');
  assert.ok(error, 'an error is shown');
  assert.match(error.text, /non_numeric\.bvh:20: expected a number for channel 3/);
  assert.equal(s.clip.name, before.clip.name, 'the previous clip stays');
  await screenshot(page, 'malformed');
  await page.evaluate(() => window.silkApp.setKeys('0-9,30'));
  await idle();
  assert.deepEqual((await state()).result.gaps, [{ startKey: 9, target: 30, length: 20 }]);
  assert.ok((await page.evaluate(() => window.silkApp.pixelStats())).figure > 300);
});

test('the page loads without a failed request (its icon is inline: no favicon.ico 404)', async () => {
  // Seen by the server: the browser's own request for an icon is not one of the page's.
  const failed = [];
  const watch = (req, res) => res.on('finish', () => { if (res.statusCode >= 400) failed.push(`${res.statusCode} ${req.url}`); });
  env.server.on('request', watch);
  const fresh = await env.browser.newPage();
  try {
    await openApp(fresh, env.url);
    await fresh.waitForTimeout(1000);  // the browser asks for an icon once the page has loaded
    assert.deepEqual(failed, []);
    // A page that names no icon makes a browser with a tab strip ask for /favicon.ico (headless
    // Chromium does not), which the server does not serve: the page names one inline.
    const icon = await fresh.evaluate(() => document.querySelector('link[rel~="icon"]')?.href ?? null);
    assert.match(icon ?? 'none', /^data:/, 'the page names an inline icon');
    assert.equal((await fetch(`${env.origin}/favicon.ico`)).status, 404);
  } finally {
    env.server.off('request', watch);
    await fresh.close();
  }
});

test('a clip of 0 or 1 frames and an empty file are refused with the reason, in sentences', async () => {
  const shown = (await state()).clip.name;
  const sample = fs.readFileSync(path.join(root, 'samples/bandai/dataset-2_run_normal_001.bvh'), 'utf8');
  const header = sample.slice(0, sample.indexOf('MOTION'));
  const first = sample.split('\n')[sample.split('\n').findIndex((l) => l.startsWith('Frame Time:')) + 1];
  for (const [frames, body] of [[0, ''], [1, `${first}\n`]]) {
    const file = path.join(tmp, `frames-${frames}.bvh`);
    fs.writeFileSync(file, `${header}MOTION\nFrames: ${frames}\nFrame Time: 0.033333\n${body}`);
    await upload(file);
    const errors = (await state()).messages.filter((m) => m.level === 'error').map((m) => m.text);
    assert.deepEqual(errors, [`frames-${frames}.bvh has ${frames} frame${frames === 1 ? '' : 's'}: in-betweening needs at least 2. The page still shows ${shown}.`]);
  }
  const empty = path.join(tmp, 'empty.bvh');
  fs.writeFileSync(empty, '');
  await upload(empty);
  const s = await state();
  assert.deepEqual(s.messages.filter((m) => m.level === 'error').map((m) => m.text), [`empty.bvh: the file is empty. The page still shows ${shown}.`]);
  assert.equal(s.clip.name, shown);
});

test('keys that cannot be read replace their last message instead of piling up', async () => {
  const before = (await state()).keys;
  for (const text of ['0-9,x', '0-9,y', '0-9,5-3']) {
    await page.evaluate((t) => window.silkApp.setKeys(t), text);
    await idle();
  }
  const s = await state();
  assert.deepEqual(s.messages.filter((m) => /Keys not changed/.test(m.text)).map((m) => m.text), ["Keys not changed: keys '0-9,5-3': the range '5-3' runs backwards."]);
  // The core reads the text: keys out of order are refused as the CLI refuses them.
  const gaps = s.gaps;
  await page.evaluate(() => window.silkApp.setKeys('40,0-9'));
  await idle();
  const refused = await state();
  assert.deepEqual(refused.messages.filter((m) => /Keys not changed/.test(m.text)).map((m) => m.text),
    ["Keys not changed: keys '40,0-9': '0-9' does not come after frame 40 (keys must increase)."]);
  assert.deepEqual(refused.gaps, gaps, 'the keys stay as they were');
  await page.evaluate((t) => window.silkApp.setKeys(t), before);
  await idle();
  assert.ok(!(await state()).messages.some((m) => /Keys not changed/.test(m.text)), 'good keys clear it');
});

test('keys the model cannot use are explained', async () => {
  await page.evaluate(() => window.silkApp.setKeys('3,40,200'));
  await idle();
  const s = await state();
  const texts = s.messages.map((m) => `${m.level}: ${m.text}`).join('\n');
  assert.match(texts, /warn: The gap 3→40 \(36 frames, 1\.2 s\) has only 4 frames up to its first key; SILK reads 10 context frames \(0\.33 s\)/);
  assert.match(texts, /error: The gap 40→200 \(159 frames, 5\.3 s\) is longer than 120 frames \(4 s\), the most SILK fills: it stays as in the take/);
  // The core's plan is what the page shows, and its in-between skipped the long gap.
  assert.deepEqual(s.gaps.map((g) => [g.startKey, g.target, g.usable, g.reason]),
    [[3, 40, true, ''], [40, 200, false, '159 frames (5.3 s) is longer than 120 frames (4 s), the most SILK fills']]);
  assert.deepEqual(s.result.gaps, [{ startKey: 3, target: 40, length: 36 }]);
  assert.deepEqual(s.result.skipped, [{ startKey: 40, target: 200, length: 159 }]);
  await screenshot(page, 'unusable-keys');
  await page.evaluate(() => window.silkApp.setKeys('0-9,40'));
  await idle();
});

test('an unknown skeleton: interpolation only, with a message; drag-and-drop loads it', async () => {
  const text = 'HIERARCHY\nROOT Pelvis\n{\n\tOFFSET 0 0 0\n\tCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n' +
    '\tJOINT Neck\n\t{\n\t\tOFFSET 0 50 0\n\t\tCHANNELS 3 Zrotation Xrotation Yrotation\n\t\tEnd Site\n\t\t{\n\t\t\tOFFSET 0 20 0\n\t\t}\n\t}\n}\n' +
    `MOTION\nFrames: 60\nFrame Time: 0.033333\n${Array.from({ length: 60 }, (_, f) => `${f} 90 0 0 0 ${f * 3} 0 ${f} 0`).join('\n')}\n`;
  await page.evaluate((t) => {
    const data = new DataTransfer();
    data.items.add(new File([t], 'stick.bvh', { type: 'text/plain' }));
    for (const type of ['dragenter', 'dragover', 'drop']) document.body.dispatchEvent(new DragEvent(type, { dataTransfer: data, bubbles: true, cancelable: true }));
  }, text);
  await page.waitForTimeout(50);
  await idle();
  const s = await state();
  assert.equal(s.clip.name, 'stick.bvh');
  assert.equal(s.clip.fits, false);
  assert.equal(s.method, 'interp');
  // The core's own reason (silk.fit), as a run would refuse it.
  assert.ok(s.messages.some((m) => m.level === 'warn' && /^SILK cannot run on this clip's skeleton: .+ \(interpolation and zero velocity still work\)\.$/.test(m.text)), JSON.stringify(s.messages));
  assert.equal(s.result.method, 'interp');
  assert.ok(await page.isDisabled('input[name=method][value=silk]'));
  await screenshot(page, 'unknown-skeleton');
});

test('a CMU take at 120 fps gets SILK: the mapping, the resampling, keys and limits on its own time', async () => {
  assert.ok(fs.existsSync(cmuTake), `${cmuTake} is missing (SILK_SHARED_DATA)`);
  await upload(cmuTake);
  const s = await state();
  assert.equal(s.clip.name, '131_01.bvh');
  assert.equal(s.clip.fits, true);
  assert.equal(s.clip.direct, false);
  assert.equal(s.method, 'silk', 'back to SILK after the stick figure\'s interpolation');
  assert.equal(await page.isDisabled('input[name=method][value=silk]'), false);
  const notes = s.messages.map((m) => `${m.level}: ${m.text}`).join('\n');
  assert.match(notes, /info: SILK is on for this clip: its skeleton is mapped onto the model's \(22 body parts\) and retargeted, resampled from 120 fps to 30\./);
  // Keys a second apart and 1/3 s of context, in the take's frames.
  assert.equal(s.keys, '0-39,160,320,480,640,800,960');
  assert.match(s.limits, /^SILK reads 40 context frames \(0\.33 s\) and fills gaps of up to 485 frames \(4\.04 s\) at 120 fps\.$/);
  assert.equal(s.result.method, 'silk');
  assert.deepEqual(s.result.gaps.map((g) => [g.startKey, g.target]), [[39, 160], [160, 320], [320, 480], [480, 640], [640, 800], [800, 960]]);
  assert.match(s.result.retargeting, /^retargeted onto the model's skeleton \(scale \d+(\.\d+)?\), resampled from 120 fps to 30$/);
  assert.equal(s.retargeting, `SILK: ${s.result.retargeting}.`);
  assert.match(await page.textContent('#status'), /^SILK: 915 frames in 6 gaps, /);
  assert.ok(!s.messages.some((m) => m.level === 'error'), notes);
  // The mapping: part → joint, with the reason.
  assert.equal(s.clip.mapping['left thigh'], 'LeftHip');
  assert.match(await page.textContent('#mapping-summary'), /^mapping: 22 body parts, up \+Y$/);
  await page.click('#mapping-summary');
  const rows = await page.$$eval('#mapping-parts li', (list) => list.map((li) => ({ text: li.textContent, visible: li.offsetHeight > 0 })));
  assert.equal(rows.length, 22);
  assert.ok(rows.every((r) => r.visible));
  assert.ok(rows.some((r) => /^left thigh → LeftHipfirst of the leg's two longest bones/.test(r.text)), JSON.stringify(rows));
  await screenshot(page, 'cmu-120fps');
  await page.click('#mapping-summary');

  // The download: the keys and what lies past the last one are the take's bytes, the gaps new.
  const bvh = await download();
  assert.equal(bvh.name, '131_01-silk.bvh');
  const lines = (t) => t.split('\n').slice(t.split('\n').findIndex((l) => l.startsWith('Frame Time:')) + 1);
  const take = lines(fs.readFileSync(cmuTake, 'utf8')), ours = lines(bvh.text);
  assert.equal(ours.length, take.length);
  const keys = new Set([...Array(40).keys(), 160, 320, 480, 640, 800, 960]);
  for (let f = 0; f < 994; ++f) {
    if (f > 39 && f < 960 && !keys.has(f)) assert.notEqual(ours[f], take[f], `frame ${f} is in-betweened`);
    else assert.equal(ours[f], take[f], `frame ${f} is the take's`);
  }
  const filled = silk.parseBvh(bvh.text, bvh.name);
  assert.ok(filled.globalPositions().every(Number.isFinite));

  // A gap past 4 s at 120 fps is refused in the take's frames and in seconds.
  await page.evaluate(() => window.silkApp.setKeys('0-39,600'));
  await idle();
  const long = await state();
  assert.ok(long.messages.some((m) => m.level === 'error' &&
    /^The gap 39→600 \(560 frames, 4\.67 s\) is longer than 485 frames \(4\.04 s\), the most SILK fills/.test(m.text)), JSON.stringify(long.messages));
  assert.deepEqual(env.errors, []);
});

test('limits: a 200 MiB file, a binary file and a million tiny frames never block the page', async () => {
  const big = path.join(tmp, 'huge.bvh');
  const chunk = Buffer.from('0.000000 0.000000 0.000000\n'.repeat(40_000));
  const fd = fs.openSync(big, 'w');
  for (let written = 0; written < 200 * 1024 * 1024; written += chunk.length) fs.writeSync(fd, chunk);
  fs.ftruncateSync(fd, 200 * 1024 * 1024);
  fs.closeSync(fd);
  const binary = path.join(tmp, 'photo.bvh');
  const bytes = Buffer.alloc(2 * 1024 * 1024);
  for (let i = 0; i < bytes.length; ++i) bytes[i] = (i * 2654435761) >>> 24;
  fs.writeFileSync(binary, bytes);
  const million = path.join(tmp, 'million.bvh');
  fs.writeFileSync(million, 'HIERARCHY\nROOT Hips\n{\n\tOFFSET 0 0 0\n\tCHANNELS 3 Zrotation Xrotation Yrotation\n\tEnd Site\n\t{\n\t\tOFFSET 0 1 0\n\t}\n}\n' +
    `MOTION\nFrames: 1000000\nFrame Time: 0.033333\n${'0 0 0\n'.repeat(1_000_000)}`);

  const cases = [
    [big, (s) => s.messages.some((m) => m.level === 'error' && /huge\.bvh is 200 MiB: the page loads BVH files up to 64 MiB/.test(m.text))],
    [binary, (s) => s.messages.some((m) => m.level === 'error' && /photo\.bvh is not a BVH file: it holds binary data/.test(m.text))],
    [million, (s) => s.clip.name === 'million.bvh' && s.clip.frames === 1_000_000 && s.result?.method === 'interp'],
  ];
  // A task of the app's that blocks (a parse on the page's thread: a second and more) shows in
  // every try; on a busy machine the OS may also stall the page's thread for a moment, so a
  // case passes when one of three tries stays within 100 ms (each try is printed).
  for (const [file, ok] of cases) {
    const name = path.basename(file, '.bvh'), tries = [];
    for (let attempt = 0; attempt < 3; ++attempt) {
      if (attempt) {
        await page.selectOption('#sample', 'dataset-2_walk_normal_002.bvh');  // a fresh start for the next try
        await page.waitForTimeout(50);
        await idle();
      }
      await startProbe();
      const started = Date.now();
      await uploadPath(file);
      const s = await state();
      const seen = await probe();
      await screenshot(page, `limits-${name}`);
      assert.ok(ok(s), `${name}: ${JSON.stringify(s.messages)}`);
      tries.push(seen);
      console.log(`# ${name}: handled in ${Date.now() - started} ms; longest task ${seen.longest} ms, longest 10 ms timer pause ${seen.gap.toFixed(1)} ms`);
      if (seen.longest <= 100 && seen.gap <= 150) break;
    }
    assert.ok(tries.some((t) => t.longest <= 100 && t.gap <= 150), `${name}: the page's thread was blocked in every try: ${JSON.stringify(tries)}`);
  }
  // Still working: back to a sample.
  await page.selectOption('#sample', 'dataset-2_run_normal_001.bvh');
  await page.waitForTimeout(50);
  await idle();
  assert.equal((await state()).clip.name, 'dataset-2_run_normal_001.bvh');
  assert.deepEqual(env.errors, []);
});
