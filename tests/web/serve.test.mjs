// The app's static server (scripts/serve.mjs) under aborted downloads: a client that stops
// reading a large file and closes the connection must leave no file descriptor behind. With
// only 64 descriptors the server keeps serving after hundreds of them, and its count of open
// descriptors (/proc/<pid>/fd, Linux) comes back to where it started.
import assert from 'node:assert/strict';
import { spawn } from 'node:child_process';
import fs from 'node:fs';
import http from 'node:http';
import { once } from 'node:events';
import { test } from 'node:test';

import { root } from './support.mjs';

const ABORTS = 300;
const large = '/models/silk-small-bandai.onnx';  // 3.5 MB: far more than one read of the stream

/** Starts the server with `limit` file descriptors; resolves to { child, origin, exited }. */
async function serve(limit) {
  const child = spawn('bash', ['-c', `ulimit -n ${limit} && exec node scripts/serve.mjs --port 0`], { cwd: root, stdio: ['ignore', 'pipe', 'pipe'] });
  let stderr = '';
  child.stderr.on('data', (d) => { stderr += d; });
  const exited = once(child, 'exit').then(([code, signal]) => ({ code, signal, stderr }));
  let out = '';
  for await (const chunk of child.stdout) {
    out += chunk;
    const url = out.match(/(http:\/\/[\d.]+:\d+)\//);
    if (url) return { child, origin: url[1], exited };
  }
  throw new Error(`the server did not start: ${stderr}`);
}

/** A GET that reads the first chunk of the body, then closes the connection. */
function abortedGet(origin) {
  return new Promise((resolve, reject) => {
    const req = http.get(`${origin}${large}`, { agent: false }, (res) => {
      if (res.statusCode !== 200) reject(new Error(`${large}: ${res.statusCode}`));
      res.once('data', () => {
        req.destroy();
        resolve();
      });
    });
    req.on('error', (e) => (req.destroyed ? resolve() : reject(e)));
  });
}

async function status(url) {
  const response = await fetch(url);
  await response.arrayBuffer();
  return response.status;
}

const descriptors = (pid) => fs.readdirSync(`/proc/${pid}/fd`).length;

test('aborted downloads leave no file descriptor open, and the server keeps serving under ulimit -n 64', { timeout: 120_000 }, async (t) => {
  if (!fs.existsSync('/proc/self/fd')) return t.skip('needs /proc (Linux) to count descriptors');
  const { child, origin, exited } = await serve(64);
  let died = null;
  exited.then((e) => { died = e; });
  try {
    assert.equal(await status(`${origin}/web/app/`), 200);
    const start = descriptors(child.pid);
    for (let i = 0; i < ABORTS; i += 10) {
      try {
        await Promise.all(Array.from({ length: 10 }, () => abortedGet(origin)));
      } catch (e) {
        await Promise.race([exited, new Promise((resolve) => setTimeout(resolve, 1000))]);
        throw new Error(died ? `the server died after ${i} to ${i + 10} aborted downloads: ${died.stderr.match(/\w*Error.*$/m)?.[0] ?? died.stderr}` : e.message);
      }
    }
    assert.equal(await status(`${origin}/web/app/index.html`), 200);
    assert.equal(await status(`${origin}${large}`), 200, 'the large file is still served whole');
    // The server closes each file once it sees its connection close: give it a moment.
    let open = descriptors(child.pid);
    for (let wait = 0; open > start && wait < 50; ++wait) {
      await new Promise((resolve) => setTimeout(resolve, 100));
      open = descriptors(child.pid);
    }
    assert.ok(open <= start, `${open} descriptors open after ${ABORTS} aborted downloads, ${start} before`);
  } finally {
    child.kill();
  }
});
