// The app's body and its glTF download in Debian's Chromium (headless, software WebGL): the
// figures are shaded limbs, balls and a torso from instanced meshes whose matrices change from
// frame to frame while nothing is rebuilt; the sun casts their shadows onto the ground; left and
// right differ in colour by the core's mapping; a generated frame shows a badge and the
// in-between's generated colours. "Download glTF" gives a .glb that three.js's GLTFLoader reads
// back (Node side) with the in-between's frames, joints and poses, those of the BVH downloaded
// beside it. Screenshots of the look go to build/browser-artifacts/.
//
//   node --test tests/browser/            (needs /usr/bin/chromium and web/dist: scripts/build wasm)
import assert from 'node:assert/strict';
import fs from 'node:fs';
import path from 'node:path';
import { test } from 'node:test';

import { assertGlbMatchesClip } from '../web/glb.mjs';
import { appSession, root, screenshot, sharedData } from './browser.mjs';

const sample = path.join(root, 'samples/bandai/dataset-2_walk_normal_001.bvh');
const lafanTake = path.join(sharedData, 'lafan1-excerpts/walk1_subject1__frames0-1799.bvh');
let env, page, silk, tmp, state, idle;
appSession('silk-body-', { modelBytes: null }, (s) => ({ env, page, silk, tmp, state, idle } = s));

/** Shows frame f as the scrub bar does, and waits until it is drawn. */
async function showFrame(f) {
  await page.evaluate(async (frame) => {
    const scrub = document.getElementById('scrub');
    scrub.value = String(frame);
    scrub.dispatchEvent(new Event('input'));
    await window.silkApp.viewer.rendered();
  }, f);
}

async function download(button) {
  const [file] = await Promise.all([page.waitForEvent('download'), page.click(button)]);
  const target = path.join(tmp, file.suggestedFilename());
  await file.saveAs(target);
  return { name: file.suggestedFilename(), path: target };
}

/** Points the camera at the in-between's hips from the front, a little above: for screenshots. */
async function closeUp() {
  await page.evaluate(async () => {
    const v = window.silkApp.viewer, f = v.frame, h = v.height, hip = v.result.joint(f, v.hip);
    const mid = hip.clone().sub(v.mode === 'side' ? v.across : hip.clone().set(0, 0, 0));
    v.controls.target.copy(mid);
    v.camera.position.set(mid.x + h * 1.2, mid.y + h * 0.45, mid.z + h * 2);
    v.controls.update();
    await v.rendered();
  });
}

/** What the page's scene holds for the figures, read through the viewer. */
function sceneSummary() {
  return page.evaluate(() => {
    const v = window.silkApp.viewer;
    const figure = (body) => ({
      meshes: body.meshes.map((m) => ({ instanced: m.isInstancedMesh, count: m.count, castShadow: m.castShadow, visible: m.visible, inScene: m.parent === v.scene })),
      bones: body.bones.length, shown: body.shown.length,
    });
    const lights = [];
    v.scene.traverse((o) => { if (o.isDirectionalLight) lights.push({ castShadow: o.castShadow, map: o.shadow.mapSize.x }); });
    const receivers = [];
    v.scene.traverse((o) => { if (o.isMesh && o.receiveShadow) receivers.push(o.material.type); });
    return {
      result: figure(v.result), take: figure(v.take), lights, receivers, shadowMap: v.renderer.shadowMap.enabled,
      geometries: v.renderer.info.memory.geometries, children: v.scene.children.length,
    };
  });
}

test('the body: limbs, balls and torso instanced per bone and joint, shadows cast on the ground, rebuilt for nothing while playing', async () => {
  const s = await state();
  assert.equal(s.clip.name, 'dataset-2_walk_normal_001.bvh');
  const scene = await sceneSummary();
  assert.ok(scene.shadowMap, 'the renderer draws shadows');
  assert.ok(scene.lights.some((l) => l.castShadow), `a light casts shadows: ${JSON.stringify(scene.lights)}`);
  assert.deepEqual(scene.receivers, ['ShadowMaterial'], 'the ground catches them');
  for (const name of ['result', 'take']) {
    const { meshes, bones, shown } = scene[name];
    // Bandai Namco: 21 joints from the hips down (joint_Root, at the world's origin, is not the body), 20 bones.
    assert.equal(shown, 21);
    assert.equal(bones, 20);
    assert.ok(meshes.every((m) => m.instanced && m.inScene && m.castShadow), JSON.stringify(meshes));
    const [limbs, tubes, balls] = meshes;
    assert.equal(limbs.count + tubes.count, bones, 'a limb or a torso segment per bone');
    assert.ok(tubes.count >= 1, 'the torso is a column');
    assert.equal(balls.count, shown, 'a ball per joint');
  }

  // Shadows: the ground under the figures darkens when the sun casts them.
  const shadowPixels = await page.evaluate(() => {
    const v = window.silkApp.viewer, gl = v.renderer.getContext();
    const read = () => {
      v.renderer.render(v.scene, v.camera);
      const px = new Uint8Array(gl.drawingBufferWidth * gl.drawingBufferHeight * 4);
      gl.readPixels(0, 0, gl.drawingBufferWidth, gl.drawingBufferHeight, gl.RGBA, gl.UNSIGNED_BYTE, px);
      return px;
    };
    const lit = read();
    v.sun.castShadow = false;
    const unlit = read();
    v.sun.castShadow = true;
    let darker = 0;
    for (let i = 0; i < lit.length; i += 4) if (lit[i] + lit[i + 1] + lit[i + 2] + 30 < unlit[i] + unlit[i + 1] + unlit[i + 2]) ++darker;
    return darker;
  });
  assert.ok(shadowPixels > 500, `the figures' shadows darken ${shadowPixels} pixels of the ground`);

  // Playing rewrites the instances' matrices; no mesh or geometry is made.
  const before = await page.evaluate(() => Array.from(window.silkApp.viewer.result.limbs.instanceMatrix.array.slice(0, 16)));
  for (const f of [5, 25, 60]) await showFrame(f);
  const later = await sceneSummary();
  const after = await page.evaluate(() => Array.from(window.silkApp.viewer.result.limbs.instanceMatrix.array.slice(0, 16)));
  assert.notDeepEqual(after, before, 'the limbs moved');
  assert.equal(later.geometries, scene.geometries, 'no geometry was made');
  assert.equal(later.children, scene.children, 'no object was added');
  await showFrame(0);
  await closeUp();
  await screenshot(page, 'body-side-by-side');
  assert.deepEqual(env.errors, []);
});

test('left and right differ in colour by the core\'s mapping; a generated frame has its badge and colours', async () => {
  /** The in-between's side of each joint, its balls' colours (linear RGB) by joint, and whether the badge shows. */
  const look = async (f) => {
    await showFrame(f);
    return page.evaluate(() => {
      const body = window.silkApp.viewer.result, rgb = Array.from(body.joints.instanceColor.array);
      return { sides: body.sides, badge: !document.querySelector('[data-testid=generated-badge]').hidden,
        ball: Object.fromEntries(body.shown.map((j, i) => [j, rgb.slice(i * 3, i * 3 + 3)])) };
    });
  };
  const s = await state();
  const parsed = silk.parseBvh(fs.readFileSync(sample, 'utf8'), 'sample.bvh'), { names } = parsed.skeleton;
  parsed.dispose();
  const joint = (part) => names.indexOf(s.clip.mapping[part]);
  const [leftHand, rightHand, leftFoot, rightFoot, hips] = ['left hand', 'right hand', 'left foot', 'right foot', 'hips'].map(joint);
  assert.ok([leftHand, rightHand, leftFoot, rightFoot, hips].every((j) => j >= 0), 'the mapping names joints of the clip');

  const atKey = await look(s.result.gaps[0].target);
  assert.equal(atKey.badge, false, 'no badge on a key');
  assert.deepEqual([atKey.sides[leftHand], atKey.sides[rightHand], atKey.sides[leftFoot], atKey.sides[rightFoot], atKey.sides[hips]],
    ['left', 'right', 'left', 'right', 'middle']);
  const luminance = ([r, g, b]) => 0.2126 * r + 0.7152 * g + 0.0722 * b;
  for (const [left, right] of [[leftHand, rightHand], [leftFoot, rightFoot]])
    assert.ok(luminance(atKey.ball[left]) > 1.5 * luminance(atKey.ball[right]), `the left side is lighter than the right (${atKey.ball[left]} vs ${atKey.ball[right]})`);
  await closeUp();
  await screenshot(page, 'body-key-frame');

  const inGap = await look(s.result.gaps[0].startKey + 5);
  assert.equal(inGap.badge, true, 'a generated frame has its badge');
  const blueish = ([r, , b]) => b > r, orangeish = ([r, , b]) => r > b;
  assert.ok(blueish(atKey.ball[hips]) && orangeish(inGap.ball[hips]), `keys blue, generated frames orange: ${atKey.ball[hips]}, ${inGap.ball[hips]}`);
  await closeUp();
  await screenshot(page, 'body-generated-frame');

  // The ghost: the take drawn over the in-between, see-through and casting no shadow.
  await page.selectOption('#mode', 'ghost');
  await page.evaluate(() => window.silkApp.viewer.rendered());
  const ghost = await page.evaluate(() => {
    const v = window.silkApp.viewer;
    return { transparent: v.materials.take.transparent, opacity: v.materials.take.opacity, shadow: v.take.meshes.some((m) => m.castShadow), result: v.result.meshes.every((m) => m.visible) };
  });
  assert.deepEqual(ghost, { transparent: true, opacity: 0.3, shadow: false, result: true });
  await closeUp();
  await screenshot(page, 'body-ghost');
  await page.selectOption('#mode', 'take');
  assert.equal(await page.evaluate(() => document.querySelector('[data-testid=generated-badge]').hidden), true, 'the take alone has no generated frames');
  await page.selectOption('#mode', 'side');
  assert.deepEqual(env.errors, []);
});

test('Download glTF: a .glb of the in-between with the clip\'s frames, joints and poses (those of the BVH beside it)', async () => {
  const s = await state();
  assert.equal(s.result.method, 'silk');
  assert.equal(await page.isEnabled('#download-glb'), true);
  const glb = await download('#download-glb');
  assert.equal(glb.name, 'dataset-2_walk_normal_001-silk.glb');
  const bvh = await download('#download');
  const clip = silk.parseBvh(fs.readFileSync(bvh.path, 'utf8'), bvh.name);
  assert.equal(clip.frames, s.clip.frames);
  const bytes = fs.readFileSync(glb.path);
  const buffer = bytes.buffer.slice(bytes.byteOffset, bytes.byteOffset + bytes.byteLength);
  const { startKey, target } = s.result.gaps[0];
  const mid = Math.floor((startKey + target) / 2);
  await assertGlbMatchesClip(buffer, clip, { frames: [0, startKey, mid, target, clip.frames - 1], label: glb.name });
  // It is the in-between: in the gap, not the take.
  const take = silk.parseBvh(fs.readFileSync(sample, 'utf8'), 'take.bvh');
  const J = take.skeleton.names.length, a = take.globalPositions(), b = clip.globalPositions();
  let moved = 0;
  for (let i = mid * J * 3; i < (mid + 1) * J * 3; ++i) moved = Math.max(moved, Math.abs(a[i] - b[i]));
  assert.ok(moved > 0.5, `the gap's frames are SILK's (${moved} cm from the take)`);
  take.dispose();
  clip.dispose();
});

test('another rig (a LaFAN1 excerpt): its body, its sides and its .glb', async () => {
  assert.ok(fs.existsSync(lafanTake), `${lafanTake} is missing (SILK_SHARED_DATA)`);
  await page.setInputFiles('#file', lafanTake);
  await page.waitForFunction((name) => window.silkApp.state().clip?.name === name && window.silkApp.state().result, path.basename(lafanTake), { timeout: 60_000 });
  await idle();
  const s = await state();
  const scene = await sceneSummary();
  // LaFAN1: 22 joints, the hips the root: every joint drawn, 21 bones.
  assert.equal(scene.result.shown, 22);
  assert.equal(scene.result.bones, 21);
  const sides = await page.evaluate(() => window.silkApp.viewer.result.sides);
  assert.equal(sides[1], 'left', 'LeftUpLeg');
  assert.equal(sides[5], 'right', 'RightUpLeg');
  assert.equal(sides[9], 'middle', 'Spine');
  await showFrame(s.result.gaps[0].startKey + 10);
  await closeUp();
  await screenshot(page, 'body-lafan1');

  const glb = await download('#download-glb');
  assert.equal(glb.name, 'walk1_subject1__frames0-1799-silk.glb');
  const bvh = await download('#download');
  const clip = silk.parseBvh(fs.readFileSync(bvh.path, 'utf8'), bvh.name);
  const bytes = fs.readFileSync(glb.path);
  await assertGlbMatchesClip(bytes.buffer.slice(bytes.byteOffset, bytes.byteOffset + bytes.byteLength), clip, { label: glb.name });
  clip.dispose();
  assert.deepEqual(env.errors, []);
});
