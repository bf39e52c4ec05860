// A filmstrip of one in-between beside the take: every `--every`th frame from one key to the
// next, drawn as stick figures seen from the side, one row per method and one for the take.
// Everything is computed by the npm package (the wasm core: in-betweening and forward
// kinematics); this file only projects and draws. Needs `scripts/build wasm` (web/dist/).
//
//   node bench/filmstrip.mjs [--clip F.bvh] [--keys 0-9,40,80] [--from 40] [--to 80]
//                            [--every 5] [--methods silk,interp] -o docs/images/filmstrip.svg
import { readFileSync, writeFileSync } from 'node:fs';
import { basename } from 'node:path';

import { createSilk } from '../web/node.js';

const args = {
  clip: 'samples/bandai/dataset-2_walk_normal_001.bvh',
  keys: '0-9,40,80',
  from: '40',
  to: '80',
  every: '5',
  methods: 'silk,interp',
  o: '',
};
for (let i = 2; i < process.argv.length; i += 2) {
  const name = process.argv[i].replace(/^--?/, '');
  if (!(name in args) || i + 1 >= process.argv.length) {
    console.error(`usage: node bench/filmstrip.mjs [--${Object.keys(args).join(' V] [--')} V]`);
    process.exit(2);
  }
  args[name] = process.argv[i + 1];
}
if (!args.o) {
  console.error('filmstrip: -o OUT.svg is required');
  process.exit(2);
}

// The app's palettes (web/app/viewer.js): keys blue, generated frames orange, the take grey.
const PALETTE = {
  key: { left: '#9fd4ff', middle: '#4aa3ff', right: '#1c5dab' },
  filled: { left: '#ffd3a1', middle: '#ff9f43', right: '#b85a10' },
  take: { left: '#f4f6f9', middle: '#c4cad3', right: '#7a828e' },
};
const BACKGROUND = '#15181d';
const GHOST = '#3a414c';
const NAMES = { silk: 'SILK', interp: 'interpolation', zero: 'zero velocity' };

const silk = await createSilk();
const clip = silk.parseBvh(readFileSync(args.clip, 'utf8'), basename(args.clip));
const from = Number(args.from), to = Number(args.to), every = Number(args.every);
const frames = [];
for (let f = from; f < to; f += every) frames.push(f);
frames.push(to);

const { names, parents } = clip.skeleton;
const J = names.length;
const hip = clip.profile.hip;
const take = clip.globalPositions();
const rows = [];
for (const method of args.methods.split(',')) {
  const result = await silk.inbetween(clip, args.keys, { method });
  rows.push({ label: NAMES[method] ?? method, positions: result.clip.globalPositions(), filled: result.filled });
  result.clip.dispose();
}
rows.push({ label: 'take', positions: take, filled: null });

// Each joint's side (the mapping's left and right parts and what hangs below them), and the
// bones drawn: those below the hips (a root such as Bandai Namco's joint_Root stays on the floor).
const side = new Array(J).fill(null);
for (const p of clip.mapping?.parts ?? []) {
  if (p.part.startsWith('left ')) side[p.index] = 'left';
  if (p.part.startsWith('right ')) side[p.index] = 'right';
}
const sideOf = (j) => {
  for (let k = j; k >= 0; k = parents[k]) if (side[k]) return side[k];
  return 'middle';
};
const below = (j) => {
  for (let k = j; k >= 0; k = parents[k]) if (k === hip) return true;
  return false;
};
const bones = [];
for (let j = 0; j < J; ++j) if (parents[j] >= 0 && below(parents[j])) bones.push([parents[j], j]);
const head = clip.mapping?.parts.find((p) => p.part === 'head')?.index ?? -1;

// Seen from the side: x along the take's direction of travel over the frames shown, y up, depth
// toward the viewer (the figure's right side when it walks to the right). Each cell is centred
// on the take's hips at its frame, so a figure's offset from the take is its root's error.
const at = (pos, f, j) => [pos[(f * J + j) * 3], pos[(f * J + j) * 3 + 1], pos[(f * J + j) * 3 + 2]];
const h0 = at(take, from, hip), h1 = at(take, to, hip);
let dx = h1[0] - h0[0], dz = h1[2] - h0[2];
const len = Math.hypot(dx, dz) || 1;
dx /= len;
dz /= len;
const project = (p, centre) => ({ x: (p[0] - centre[0]) * dx + (p[2] - centre[2]) * dz, y: p[1], depth: p[2] * dx - p[0] * dz });

let height = 0;
for (let f = from; f <= to; ++f) for (let j = 0; j < J; ++j) height = Math.max(height, at(take, f, j)[1]);
const cellW = 96, cellH = 150, labelW = 104, top = 28, scale = (cellH - 24) / (height * 1.05);
const W = labelW + cellW * frames.length, H = top + cellH * rows.length + 8;
const num = (v) => (Math.round(v * 10) / 10).toString();
const out = [];
out.push(`<svg xmlns="http://www.w3.org/2000/svg" width="${W}" height="${H}" viewBox="0 0 ${W} ${H}" font-family="sans-serif" font-size="12">`);
out.push(`<rect width="${W}" height="${H}" fill="${BACKGROUND}"/>`);
const keys = new Set(rows[0].filled ? frames.filter((f) => !rows[0].filled[f]) : []);
frames.forEach((f, i) => {
  const cx = labelW + cellW * (i + 0.5);
  out.push(`<text x="${cx}" y="18" fill="#c4cad3" text-anchor="middle">${keys.has(f) ? `key ${f}` : f}</text>`);
});

// One figure: its bones far side first, the head a ring.
const figure = (pos, f, centre, cx, ground, palette, width) => {
  const pts = [];
  for (let j = 0; j < J; ++j) pts.push(project(at(pos, f, j), centre));
  const order = bones.map(([a, b]) => [a, b, pts[a].depth + pts[b].depth]).sort((u, v) => u[2] - v[2]);
  const X = (p) => num(cx + p.x * scale), Y = (p) => num(ground - p.y * scale);
  out.push(`<g stroke-width="${width}" stroke-linecap="round" fill="none">`);
  for (const [a, b] of order) {
    const colour = palette === null ? GHOST : palette[sideOf(b)];
    out.push(`<line x1="${X(pts[a])}" y1="${Y(pts[a])}" x2="${X(pts[b])}" y2="${Y(pts[b])}" stroke="${colour}"/>`);
  }
  if (head >= 0) {
    const colour = palette === null ? GHOST : palette.middle;
    out.push(`<circle cx="${X(pts[head])}" cy="${Y(pts[head])}" r="${num(9 * scale * height / 170)}" stroke="${colour}"/>`);
  }
  out.push('</g>');
};

rows.forEach((row, r) => {
  const ground = top + cellH * (r + 1) - 10;
  out.push(`<text x="10" y="${ground - cellH / 2}" fill="#c4cad3">${row.label}</text>`);
  out.push(`<line x1="${labelW}" y1="${ground}" x2="${W}" y2="${ground}" stroke="#2c323b" stroke-width="1"/>`);
  frames.forEach((f, i) => {
    const cx = labelW + cellW * (i + 0.5);
    const centre = at(take, f, hip);
    const generated = row.filled !== null && row.filled[f];
    if (generated) figure(take, f, centre, cx, ground, null, 2.5);  // the take behind, as a ghost
    figure(row.positions, f, centre, cx, ground, row.filled === null ? PALETTE.take : generated ? PALETTE.filled : PALETTE.key, 2.5);
  });
});
out.push('</svg>');
writeFileSync(args.o, `${out.join('\n')}\n`);
clip.dispose();
console.log(`${args.o}: ${basename(args.clip)}, keys ${args.keys}, frames ${frames.join(' ')}, rows ${rows.map((r) => r.label).join(', ')}`);
