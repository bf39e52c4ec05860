// The app as an animator's tool, through its own UI in Debian's Chromium: keys set by dragging
// and clicking on the timeline, a key chosen on the ruler, then edited with the mouse on the
// gizmo (moved on the ground, turned, a hand put elsewhere by IK, one joint turned); each edit
// shows in the downloaded BVH with the in-between toward it changed, and undo (keys and buttons)
// gives back the earlier BVH byte for byte. Two sample takes joined download as one BVH of the
// expected length whose transition is SILK's, not interpolation; a second take that cannot be
// joined is refused with the core's reason. Screenshots go to build/browser-artifacts/.
//
//   node --test tests/browser/edit.test.mjs      (needs /usr/bin/chromium and web/dist)
import assert from 'node:assert/strict';
import fs from 'node:fs';
import path from 'node:path';
import { test } from 'node:test';

import { appSession, dragKeys, root, screenshot, sharedData, timelinePoint } from './browser.mjs';

const walk = 'dataset-2_walk_normal_001.bvh', run = 'dataset-2_run_normal_001.bvh';
const cmuTake = path.join(sharedData, 'cmu/131_01.bvh');
let env, page, silk, tmp, state, idle;
appSession('silk-edit-', undefined, (s) => ({ env, page, silk, tmp, state, idle } = s));

async function download() {
  const [file] = await Promise.all([page.waitForEvent('download'), page.click('#download')]);
  const target = path.join(tmp, file.suggestedFilename());
  await file.saveAs(target);
  const text = fs.readFileSync(target, 'utf8');
  return { name: file.suggestedFilename(), text, clip: silk.parseBvh(text, file.suggestedFilename()) };
}

/** The motion lines of a BVH text, one per frame. */
function frameLines(text) {
  const lines = text.split('\n');
  return lines.slice(lines.findIndex((l) => l.startsWith('Frame Time:')) + 1).filter((l) => l.trim());
}

/** A point of the timeline at frame f: on the ruler (scrubs) or on the key lane (keys). */
async function keysByTimeline(target) {
  await dragKeys(page, target);
  assert.equal((await state()).keys, `0-9,${target}`);
}

/** Shows frame f by a click on the ruler. */
async function goTo(frame) {
  const p = await timelinePoint(page, frame, 'ruler');
  await page.mouse.click(p.x, p.y);
  await idle();
  assert.equal((await state()).frame, frame);
}

async function chooseTool(tool) {
  await page.check(`input[name=tool][value=${tool}]`);
  assert.equal((await state()).edit.gizmo, tool);
}

/** Drags the gizmo's handle `axis` by (dx, dy) pixels with the mouse, in steps, and waits for the last in-between. */
async function dragHandle(axis, dx, dy, steps = 12) {
  const from = await page.evaluate((a) => window.silkApp.gizmoHandle(a), axis);
  assert.ok(from, `the gizmo shows its ${axis} handle`);
  await page.mouse.move(from.x, from.y);
  await page.mouse.down();
  for (let i = 1; i <= steps; ++i) {
    await page.mouse.move(from.x + (dx * i) / steps, from.y + (dy * i) / steps);
    await page.waitForTimeout(16);
  }
  await page.mouse.up();
  await page.waitForTimeout(50);
  await idle();
  const s = await state();
  assert.ok(!s.messages.some((m) => m.level === 'error'), JSON.stringify(s.messages));
  return s;
}

/** Clicks joint j where the edited figure draws it (picking). */
async function clickJoint(j) {
  const p = await page.evaluate((joint) => window.silkApp.jointPoint(joint), j);
  await page.mouse.click(p.x, p.y);
  await idle();
}

const vec = (P, J, f, j) => [P[(f * J + j) * 3], P[(f * J + j) * 3 + 1], P[(f * J + j) * 3 + 2]];
const dist = (a, b) => Math.hypot(a[0] - b[0], a[1] - b[1], a[2] - b[2]);
/** The largest distance of any joint between two clips' world positions over frames f0..f1-1. */
function maxDiff(a, b, f0, f1) {
  const J = a.skeleton.names.length, P = a.globalPositions(), Q = b.globalPositions();
  let m = 0;
  for (let f = f0; f < f1; ++f) for (let j = 0; j < J; ++j) m = Math.max(m, dist(vec(P, J, f, j), vec(Q, J, f, j)));
  return m;
}

async function freshWalk() {
  await page.selectOption('#sample', walk);
  await page.waitForTimeout(50);
  await idle();
  await page.check('input[name=method][value=silk]');
  await chooseToolQuietly('move');
  if (!(await page.isChecked('#carry'))) await page.check('#carry');
  await keysByTimeline(40);
}

async function chooseToolQuietly(tool) {
  await page.check(`input[name=tool][value=${tool}]`);
}

test('a key moved with the gizmo: the download holds it, later frames come along, the in-between follows; undo and redo give back each BVH byte for byte', async () => {
  await freshWalk();
  const before = await download();
  await goTo(40);
  assert.match((await state()).edit.hint, /^Key 40 \(frames 40-272: the frames after the last key come along\): drag the arrows or the square/);
  await dragHandle('XZ', 140, 40);
  await screenshot(page, 'edit-move');
  const moved = await download();
  assert.equal(moved.clip.frames, 273);
  const J = before.clip.skeleton.names.length, hip = before.clip.profile.hip;
  const P0 = before.clip.globalPositions(), P1 = moved.clip.globalPositions();
  const shift = vec(P1, J, 40, hip).map((v, k) => v - vec(P0, J, 40, hip)[k]);
  assert.ok(Math.hypot(shift[0], shift[2]) > 10, `the key moved on the ground (${shift})`);
  assert.ok(Math.abs(shift[1]) < 1e-4, `and not up or down (${shift[1]})`);
  // Every frame after the key moved with it, rigidly; the context frames stayed, byte for byte.
  for (const f of [41, 100, 272])
    for (let j = 0; j < J; ++j) {
      const expected = vec(P0, J, f, j).map((v, k) => v + shift[k]);
      assert.ok(dist(vec(P1, J, f, j), expected) < 1e-3, `frame ${f}, joint ${j} came along`);
    }
  const lines0 = frameLines(before.text), lines1 = frameLines(moved.text);
  for (let f = 0; f < 10; ++f) assert.equal(lines1[f], lines0[f], `frame ${f} keeps its bytes`);
  for (const f of [40, 41, 272]) assert.notEqual(lines1[f], lines0[f], `frame ${f} is reprinted`);
  // The in-between toward the moved key is another one, heading for it.
  assert.ok(maxDiff(before.clip, moved.clip, 10, 40) > 5, 'the gap is in-betweened again');
  const hip39 = (P) => vec(P, J, 39, hip);
  assert.ok(dist(hip39(P1), vec(P1, J, 40, hip)) < dist(hip39(P0), vec(P1, J, 40, hip)), 'the frame before the key leads to where it went');

  let s = await state();
  assert.equal(s.canUndo, true);
  await page.keyboard.press('Control+z');
  await idle();
  assert.equal((await download()).text, before.text, 'Ctrl-Z gives back the BVH before the edit, byte for byte');
  await screenshot(page, 'edit-undone');
  s = await state();
  assert.equal(s.canRedo, true);
  await page.keyboard.press('Control+Shift+z');
  await idle();
  assert.equal((await download()).text, moved.text, 'Shift-Ctrl-Z gives the edit back');
  await page.click('#undo');
  await idle();
  assert.equal((await download()).text, before.text, 'the Undo button too');
  await page.click('#redo');
  await idle();
  assert.equal((await download()).text, moved.text, 'and the Redo button');

  // Keys are undone as poses are: a key clicked, then taken back.
  const p = await timelinePoint(page, 20);
  await page.mouse.click(p.x, p.y);
  await idle();
  assert.equal((await state()).keys, '0-9,20,40');
  await page.keyboard.press('Control+z');
  await idle();
  s = await state();
  assert.equal(s.keys, '0-9,40');
  assert.equal((await download()).text, moved.text);
  await page.keyboard.press('Control+z');
  await idle();
  assert.equal((await download()).text, before.text);
  assert.deepEqual(env.errors, []);
});

test('carry off: moving the last key leaves the frames after it as they were', async () => {
  await freshWalk();
  const before = await download();
  await page.uncheck('#carry');
  await goTo(40);
  assert.match((await state()).edit.hint, /^Key 40: drag the arrows/);
  await dragHandle('XZ', -120, 30);
  const moved = await download();
  const lines0 = frameLines(before.text), lines1 = frameLines(moved.text);
  assert.notEqual(lines1[40], lines0[40]);
  for (let f = 41; f < lines0.length; ++f) assert.equal(lines1[f], lines0[f], `frame ${f} keeps its bytes`);
  await page.check('#carry');
});

test('a key turned about the vertical through the hips, and the frames after it with it', async () => {
  await freshWalk();
  const before = await download();
  await goTo(40);
  await chooseTool('turn');
  await dragHandle('Y', 160, 0);
  await screenshot(page, 'edit-turn');
  const turned = await download();
  const c = before.clip, J = c.skeleton.names.length, hip = c.profile.hip;
  const thigh = c.skeleton.names.indexOf(c.mapping.joints['left thigh']);
  const P0 = c.globalPositions(), P1 = turned.clip.globalPositions();
  const pivot = vec(P0, J, 40, hip);
  assert.ok(dist(vec(P1, J, 40, hip), pivot) < 1e-3, 'the hips stay where they were');
  const heading = (P) => { const a = vec(P, J, 40, thigh); return Math.atan2(a[0] - vec(P, J, 40, hip)[0], a[2] - vec(P, J, 40, hip)[2]); };
  const yaw = heading(P1) - heading(P0);
  assert.ok(Math.abs(Math.sin(yaw)) > Math.sin(5 * Math.PI / 180), `the key turned (${(yaw * 180 / Math.PI).toFixed(1)}°)`);
  // A later frame turned by as much about the same vertical.
  for (const f of [60, 200]) {
    const p = vec(P0, J, f, hip), d = [p[0] - pivot[0], p[2] - pivot[2]];
    const expected = [pivot[0] + Math.cos(yaw) * d[0] + Math.sin(yaw) * d[1], p[1], pivot[2] - Math.sin(yaw) * d[0] + Math.cos(yaw) * d[1]];
    assert.ok(dist(vec(P1, J, f, hip), expected) < 0.05, `frame ${f} turned with the key`);
  }
  assert.ok(maxDiff(c, turned.clip, 10, 40) > 1, 'the gap is in-betweened again');
  await page.keyboard.press('Control+z');
  await idle();
  assert.equal((await download()).text, before.text);
});

test('a hand put elsewhere: picked by a click, dragged, its arm follows by IK and nothing else moves', async () => {
  await freshWalk();
  const before = await download();
  await goTo(40);
  await chooseTool('reach');
  const c = before.clip, names = c.skeleton.names, J = names.length;
  const hand = names.indexOf(c.mapping.joints['left hand']);
  assert.equal((await state()).edit.end, 'right hand');
  await clickJoint(hand);
  let s = await state();
  assert.equal(s.edit.end, 'left hand', 'a click on the left hand picks it');
  assert.match(s.edit.hint, /^Key 40: drag the left hand/);
  await dragHandle('XY', -20, -100);
  await screenshot(page, 'edit-hand');
  const reached = await download();
  const P0 = c.globalPositions(), P1 = reached.clip.globalPositions();
  assert.ok(dist(vec(P1, J, 40, hand), vec(P0, J, 40, hand)) > 3, 'the hand moved');
  const arm = new Set(['left upper arm', 'left forearm', 'left hand'].map((p) => names.indexOf(c.mapping.joints[p])));
  const below = (j) => { for (let k = j; k >= 0; k = c.skeleton.parents[k]) if (arm.has(k)) return true; return false; };
  for (let j = 0; j < J; ++j)
    if (!below(j)) assert.ok(dist(vec(P1, J, 40, j), vec(P0, J, 40, j)) < 1e-3, `${names[j]} stays`);
  // Only the key's line changed among the take's frames; the gap before it follows.
  const lines0 = frameLines(before.text), lines1 = frameLines(reached.text);
  assert.notEqual(lines1[40], lines0[40]);
  for (const f of [0, 9, 41, 100]) assert.equal(lines1[f], lines0[f]);
  assert.ok(maxDiff(c, reached.clip, 10, 40) > 0.1, 'the gap is in-betweened again');
  await page.click('#undo');
  await idle();
  assert.equal((await download()).text, before.text);
});

test('one joint turned with the rings: it and what hangs below it turn, nothing above', async () => {
  await freshWalk();
  const before = await download();
  await goTo(40);
  await chooseTool('rotate');
  const c = before.clip, names = c.skeleton.names, J = names.length;
  const elbow = names.indexOf(c.mapping.joints['left forearm']), hand = names.indexOf(c.mapping.joints['left hand']);
  await clickJoint(elbow);
  assert.equal((await state()).edit.joint, elbow, 'a click on the elbow picks it');
  await dragHandle('X', 0, 60);
  await screenshot(page, 'edit-joint');
  const turned = await download();
  const R0 = c.localRotations(), R1 = turned.clip.localRotations();
  const q = (R, j) => Array.from(R.subarray((40 * J + j) * 4, (40 * J + j) * 4 + 4));
  const angle = (a, b) => 2 * Math.acos(Math.min(1, Math.abs(a.reduce((s, v, k) => s + v * b[k], 0))));
  assert.ok(angle(q(R1, elbow), q(R0, elbow)) > 5 * Math.PI / 180, 'the elbow turned');
  for (let j = 0; j < J; ++j) if (j !== elbow) assert.ok(angle(q(R1, j), q(R0, j)) < 1e-3, `${names[j]} keeps its local rotation`);
  const P0 = c.globalPositions(), P1 = turned.clip.globalPositions();
  assert.ok(dist(vec(P1, J, 40, hand), vec(P0, J, 40, hand)) > 1, 'the hand below it moved');
  assert.ok(dist(vec(P1, J, 40, elbow), vec(P0, J, 40, elbow)) < 1e-3, 'the elbow itself stays');
  await page.keyboard.press('Control+z');
  await idle();
  assert.equal((await download()).text, before.text);
  await chooseToolQuietly('move');
});

test('two sample takes joined: one BVH of both and the transition, SILK\'s transition is not interpolation, undo goes back', async () => {
  await freshWalk();
  const first = await download();
  const second = silk.parseBvh(fs.readFileSync(path.join(root, 'samples/bandai', run), 'utf8'), run);
  assert.equal(await page.inputValue('#join-frames'), '30');
  await page.selectOption('#join-sample', run);
  await page.waitForTimeout(50);
  await idle();
  let s = await state();
  assert.ok(!s.messages.some((m) => m.level === 'error'), JSON.stringify(s.messages));
  const frames = first.clip.frames + 30 + second.frames;
  assert.equal(s.clip.frames, frames);
  assert.equal(s.keys, `0-${first.clip.frames - 1},${first.clip.frames + 30}-${frames - 1}`);
  assert.deepEqual(s.result.gaps, [{ startKey: first.clip.frames - 1, target: first.clip.frames + 30, length: 30 }]);
  assert.equal(s.frame, first.clip.frames, 'the view goes to the transition');
  await screenshot(page, 'join');
  const bySilk = await download();
  assert.equal(bySilk.name, 'dataset-2_walk_normal_001+dataset-2_run_normal_001-silk.bvh');
  assert.equal(bySilk.clip.frames, frames);
  assert.equal(frameLines(bySilk.text).length, frames);
  assert.ok(maxDiff(bySilk.clip, first.clip, 0, first.clip.frames) < 1e-3, 'the first take is what the page showed');
  await page.check('input[name=method][value=interp]');
  await idle();
  const byInterp = await download();
  const a = first.clip.frames;
  assert.ok(maxDiff(bySilk.clip, byInterp.clip, a, a + 30) > 1, 'SILK\'s transition differs from interpolation');
  assert.ok(maxDiff(bySilk.clip, byInterp.clip, 0, a) < 1e-3 && maxDiff(bySilk.clip, byInterp.clip, a + 30, frames) < 1e-3, 'the takes are the same');
  await page.check('input[name=method][value=silk]');
  await idle();

  // The join is a clip like any other: its last key moved, then undone twice, back to the walk.
  await goTo(a + 30);
  await dragHandle('XZ', 80, 0);
  const edited = await download();
  assert.ok(maxDiff(edited.clip, bySilk.clip, a + 30, frames) > 5);
  await page.keyboard.press('Control+z');
  await idle();
  assert.equal((await download()).text, bySilk.text);
  await page.keyboard.press('Control+z');
  await idle();
  s = await state();
  assert.equal(s.clip.frames, first.clip.frames);
  assert.equal((await download()).text, first.text, 'undoing the join gives back the first take\'s BVH, byte for byte');
  assert.deepEqual(env.errors, []);
});

test('a second take that cannot be joined is refused with the reason, and the page keeps its clip', async () => {
  await freshWalk();
  const stick = path.join(tmp, 'stick.bvh');
  fs.writeFileSync(stick, 'HIERARCHY\nROOT Pelvis\n{\n\tOFFSET 0 0 0\n\tCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n' +
    '\tJOINT Neck\n\t{\n\t\tOFFSET 0 50 0\n\t\tCHANNELS 3 Zrotation Xrotation Yrotation\n\t\tEnd Site\n\t\t{\n\t\t\tOFFSET 0 20 0\n\t\t}\n\t}\n}\n' +
    `MOTION\nFrames: 60\nFrame Time: 0.033333\n${Array.from({ length: 60 }, (_, f) => `${f} 90 0 0 0 ${f * 3} 0 ${f} 0`).join('\n')}\n`);
  await page.setInputFiles('#join-file', stick);
  await page.waitForTimeout(50);
  await idle();
  let s = await state();
  assert.equal(s.clip.name, walk);
  assert.equal(s.clip.frames, 273);
  assert.ok(s.messages.some((m) => m.level === 'error' &&
    /^Could not join stick\.bvh: join: the second clip 'stick\.bvh' has no body parts to align: .+\. The page still shows dataset-2_walk_normal_001\.bvh\.$/.test(m.text)), JSON.stringify(s.messages));
  await screenshot(page, 'join-refused');
  await page.fill('#join-frames', '0');
  await page.selectOption('#join-sample', run);
  await page.waitForTimeout(50);
  await idle();
  s = await state();
  assert.equal(s.clip.frames, 273);
  assert.ok(s.messages.some((m) => m.level === 'error' && /^Could not join dataset-2_run_normal_001\.bvh: joinClips' transition is the number 0: expected a whole number of frames, at least 1\./.test(m.text)), JSON.stringify(s.messages));
  await page.fill('#join-frames', '30');
  assert.equal((await state()).canUndo, true, 'the keys set before stay undoable');
});

test('a take of another rig at 120 fps is retargeted and resampled onto the first', async () => {
  assert.ok(fs.existsSync(cmuTake), `${cmuTake} is missing (SILK_SHARED_DATA)`);
  await freshWalk();
  await page.setInputFiles('#join-file', cmuTake);
  await page.waitForTimeout(50);
  await page.waitForFunction(() => window.silkApp.state().clip.frames !== 273 || window.silkApp.state().messages.some((m) => m.level === 'error'), null, { timeout: 60_000 });
  await idle();
  const s = await state();
  assert.ok(!s.messages.some((m) => m.level === 'error'), JSON.stringify(s.messages));
  assert.equal(s.clip.joints, 22, 'the join has the first take\'s skeleton');
  const cmu = silk.parseBvh(fs.readFileSync(cmuTake, 'utf8'), '131_01.bvh');
  const resampled = s.clip.frames - 273 - 30;
  assert.ok(Math.abs(resampled - cmu.duration / (1 / 30)) <= 2, `the CMU take at 30 fps: ${resampled} frames for ${cmu.duration.toFixed(2)} s`);
  const joined = await download();
  assert.equal(joined.clip.frames, s.clip.frames);
  assert.ok(joined.clip.globalPositions().every(Number.isFinite));
  await page.keyboard.press('Control+z');
  await idle();
  assert.equal((await state()).clip.frames, 273);
});
