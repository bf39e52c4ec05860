// Shared by the browser tests and bench/browser_speed.mjs: the static server (scripts/serve.mjs)
// and Debian's Chromium driven by playwright-core, with the flags below.
import fs from 'node:fs';
import os from 'node:os';
import path from 'node:path';
import { after, before } from 'node:test';
import { fileURLToPath } from 'node:url';
import { chromium } from 'playwright-core';

import { startServer } from '../../scripts/serve.mjs';
import { createSilk } from '../../web/node.js';

export const root = path.resolve(path.dirname(fileURLToPath(import.meta.url)), '../..');
export const artifacts = path.join(root, 'build/browser-artifacts');
export const sharedData = process.env.SILK_SHARED_DATA ?? path.resolve(root, '../shared/data');

export const chromiumPath = process.env.SILK_CHROMIUM || '/usr/bin/chromium';
export const chromiumFlags = ['--no-sandbox', '--disable-gpu', '--disable-background-networking', '--disable-component-update',
  '--disable-sync', '--no-first-run', '--headless=new'];

/** { server, url, browser, page, close() }: the app's server on a free port and a fresh page (not yet opened). */
export async function open({ viewport = { width: 1280, height: 800 }, dir } = {}) {
  if (!fs.existsSync(chromiumPath)) throw new Error(`${chromiumPath} is missing: install Debian's chromium (scripts/install-deps)`);
  if (!fs.existsSync(path.join(root, 'web/dist/silk-core.wasm'))) throw new Error('web/dist/silk-core.wasm is missing: run scripts/build wasm');
  const { server, url, origin } = await startServer({ port: 0, dir });
  const browser = await chromium.launch({ executablePath: chromiumPath, args: chromiumFlags, headless: true });
  const context = await browser.newContext({ viewport, acceptDownloads: true });
  const page = await context.newPage();
  const errors = [];
  page.on('pageerror', (e) => errors.push(e.message));
  return {
    server, url, origin, browser, page, errors,
    async close() {
      await browser.close();
      await new Promise((resolve) => server.close(resolve));
    },
  };
}

/** Opens the app and waits until the sample's in-between is on screen. */
export async function openApp(page, url) {
  await page.goto(url);
  await page.waitForFunction(() => window.silkApp, null, { timeout: 30_000 });
  await page.evaluate(() => window.silkApp.ready);
}

export function screenshot(page, name) {
  fs.mkdirSync(artifacts, { recursive: true });
  return page.screenshot({ path: path.join(artifacts, `${name}.png`) });
}

/**
 * One test file's session: before its tests, the app open in a fresh page, the package in Node
 * beside it (for checks of what the page downloads; `silkOptions` as createSilk takes them) and
 * a scratch folder named `prefix`…, handed to `use` as { env, page, silk, tmp, state, idle };
 * after them all three are closed.
 */
export function appSession(prefix, silkOptions, use) {
  let session;
  before(async () => {
    const env = await open();
    const silk = await createSilk(silkOptions);
    const tmp = fs.mkdtempSync(path.join(os.tmpdir(), prefix));
    session = { env, silk, tmp };
    await openApp(env.page, env.url);
    use({
      env, page: env.page, silk, tmp,
      state: () => env.page.evaluate(() => window.silkApp.state()),
      idle: () => env.page.evaluate(() => window.silkApp.idle()),
    });
  });
  after(async () => {
    await session?.env.close();
    session?.silk.dispose();
    if (session) fs.rmSync(session.tmp, { recursive: true, force: true });
  });
}

/** Where frame `frame` sits on the page's timeline: on its key lane, or on its ruler. */
export function timelinePoint(page, frame, lane = 'keys') {
  return page.evaluate(([f, onRuler]) => {
    const canvas = document.getElementById('timeline'), r = canvas.getBoundingClientRect();
    const frames = window.silkApp.state().clip.frames, pad = 8;
    return { x: r.left + pad + ((f + 0.5) / frames) * (r.width - 2 * pad), y: r.top + (onRuler ? 10 : 20 + 18) };
  }, [frame, lane === 'ruler']);
}

/** Sets keys 0-9 (a drag across the key lane) and `target` (a click) as a user does. */
export async function dragKeys(page, target) {
  const idle = () => page.evaluate(() => window.silkApp.idle());
  await page.click('#keys-clear');
  await idle();
  const a = await timelinePoint(page, 0), b = await timelinePoint(page, 9), c = await timelinePoint(page, target);
  await page.mouse.move(a.x, a.y);
  await page.mouse.down();
  await page.mouse.move((a.x + b.x) / 2, a.y, { steps: 3 });
  await page.mouse.move(b.x, b.y, { steps: 3 });
  await page.mouse.up();
  await page.mouse.click(c.x, c.y);
  await page.waitForTimeout(50);
  await idle();
}
