#!/usr/bin/env node
// A tiny static server for the web app (Node only, no dependencies): serves the folders of the
// repository that the page loads (web/, models/, samples/ and the two npm packages it imports
// from node_modules/) with the right MIME types (application/wasm for the .wasm files), and
// sends / to the app (web/app/). Everything stays on this machine: it listens on 127.0.0.1.
//
//   node scripts/serve.mjs [--port 8080] [--host 127.0.0.1]     (PORT and HOST work too)
//
// Imported, startServer({ port: 0 }) resolves to { server, url } (tests and benches use it).
import fs from 'node:fs';
import http from 'node:http';
import path from 'node:path';
import { pipeline } from 'node:stream';
import { fileURLToPath, pathToFileURL } from 'node:url';

export const root = path.resolve(path.dirname(fileURLToPath(import.meta.url)), '..');

/** What may be served: these folders of the repository, nothing else. */
const allowed = ['web/', 'models/', 'samples/', 'node_modules/three/', 'node_modules/onnxruntime-web/',
  'node_modules/onnxruntime-common/'];

const types = {
  '.html': 'text/html; charset=utf-8', '.js': 'text/javascript; charset=utf-8', '.mjs': 'text/javascript; charset=utf-8',
  '.css': 'text/css; charset=utf-8', '.json': 'application/json; charset=utf-8', '.map': 'application/json; charset=utf-8',
  '.wasm': 'application/wasm', '.png': 'image/png', '.svg': 'image/svg+xml', '.ico': 'image/x-icon',
  '.md': 'text/markdown; charset=utf-8', '.txt': 'text/plain; charset=utf-8', '.bvh': 'text/plain; charset=utf-8',
  '.safetensors': 'application/octet-stream', '.onnx': 'application/octet-stream',
};

function send(res, status, text) {
  res.writeHead(status, { 'content-type': 'text/plain; charset=utf-8', 'cache-control': 'no-store' });
  res.end(text);
}

function handle(root, req, res) {
  if (req.method !== 'GET' && req.method !== 'HEAD') return send(res, 405, 'GET only\n');
  let rel;
  try {
    rel = decodeURIComponent(new URL(req.url, 'http://x').pathname).replace(/^\/+/, '');
  } catch {
    return send(res, 400, 'bad path\n');
  }
  if (rel === '' || rel === 'web/app') {
    res.writeHead(302, { location: '/web/app/' });
    return res.end();
  }
  if (rel.endsWith('/') || rel === '') rel += 'index.html';
  const file = path.resolve(root, rel);
  const inside = path.relative(root, file).split(path.sep).join('/');
  if (inside.startsWith('..') || path.isAbsolute(inside) || !allowed.some((a) => inside.startsWith(a)) || inside.includes('\0'))
    return send(res, 404, 'not found\n');
  sendFile(file, req, res);
}

/**
 * Sends a file. It is opened before the headers go, so that a file that cannot be opened (gone,
 * or no descriptor left) gets a status, and pipeline() closes it however the response ends:
 * an aborted download would otherwise keep its descriptor open for good.
 */
function sendFile(file, req, res) {
  fs.open(file, 'r', (err, fd) => {
    if (err) return err.code === 'ENOENT' || err.code === 'EISDIR' ? send(res, 404, 'not found\n') : send(res, 503, `cannot read the file (${err.code})\n`);
    fs.fstat(fd, (statErr, stat) => {
      if (statErr || !stat.isFile() || req.method === 'HEAD' || res.destroyed) fs.close(fd, () => {});
      if (statErr || !stat.isFile()) return send(res, 404, 'not found\n');
      res.writeHead(200, {
        'content-type': types[path.extname(file).toLowerCase()] ?? 'application/octet-stream',
        'content-length': stat.size,
        'cache-control': 'no-cache',
      });
      if (req.method === 'HEAD' || res.destroyed) return res.end();
      // A read error after the headers can only cut the response short: pipeline destroys it.
      pipeline(fs.createReadStream(null, { fd }), res, () => {});
    });
  });
}

/** Starts the server (of `dir`, the repository by default); resolves to { server, origin, url } (url: the app). */
export function startServer({ port = 8080, host = '127.0.0.1', dir = root } = {}) {
  return new Promise((resolve, reject) => {
    const server = http.createServer((req, res) => handle(dir, req, res));
    server.once('error', reject);
    server.listen(port, host, () => {
      const { port: actual } = server.address();
      resolve({ server, origin: `http://${host}:${actual}`, url: `http://${host}:${actual}/web/app/` });
    });
  });
}

if (import.meta.url === pathToFileURL(process.argv[1] ?? '').href) {
  const args = process.argv.slice(2);
  const option = (name, fallback) => {
    const i = args.indexOf(`--${name}`);
    return i >= 0 ? args[i + 1] : fallback;
  };
  const port = Number(option('port', process.env.PORT ?? 8080));
  const host = option('host', process.env.HOST ?? '127.0.0.1');
  if (!fs.existsSync(path.join(root, 'web/dist/silk-core.wasm')))
    console.error('warning: web/dist/silk-core.wasm is missing: build it with scripts/build wasm');
  startServer({ port, host }).then(({ url }) => {
    console.log(`SILK web app: ${url}   (Ctrl-C stops the server)`);
  }, (e) => {
    console.error(`cannot serve on ${host}:${port}: ${e.message}${e.code === 'EADDRINUSE' ? ' (try --port 0 or PORT=...)' : ''}`);
    process.exit(1);
  });
}
