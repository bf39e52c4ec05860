// The timeline: every frame of the clip on one strip. The upper lane (the ruler) scrubs; on the
// lower lane a click makes a frame a key (or not), a drag makes a range of context frames (with
// Shift or Alt: takes them out). Gaps between keys show their length: orange will be filled,
// red cannot be (the messages say why), a yellow edge marks a gap with a warning.

const RULER = 20, LANE = 36, PAD = 8;
const C = {
  bg: '#1d2127', lane: '#262b33', outside: '#30353d', key: '#4aa3ff', gap: 'rgba(255,159,67,0.55)',
  bad: 'rgba(235,77,75,0.7)', warn: '#f6e05e', text: '#c9d1d9', dim: '#7d8590', head: '#ffffff', filled: '#ff9f43',
};

export class Timeline {
  /** canvas; callbacks onKey(frame), onRange(first, last, remove), onScrub(frame). */
  constructor(canvas, { onKey, onRange, onScrub }) {
    this.canvas = canvas;
    this.ctx = canvas.getContext('2d');
    Object.assign(this, { onKey, onRange, onScrub });
    this.frames = 0;
    this.keys = new Int32Array(0);
    this.gaps = [];
    this.filled = null;
    this.frame = 0;
    this.drag = null;
    this.hover = -1;
    canvas.height = (RULER + LANE + PAD) * this.dpr;
    canvas.style.height = `${RULER + LANE + PAD}px`;
    canvas.addEventListener('pointerdown', (e) => this.#down(e));
    canvas.addEventListener('pointermove', (e) => this.#move(e));
    canvas.addEventListener('pointerup', (e) => this.#up(e));
    canvas.addEventListener('pointerleave', () => { this.hover = -1; this.draw(); });
    new ResizeObserver(() => this.draw()).observe(canvas);
  }

  get dpr() { return Math.min(2, window.devicePixelRatio || 1); }

  /** frames; keys (increasing Int32Array); gaps from planMessages(); filled flags of the last result (or null). */
  set({ frames = this.frames, keys = this.keys, gaps = this.gaps, filled = this.filled, frame = this.frame }) {
    Object.assign(this, { frames, keys, gaps, filled, frame });
    this.draw();
  }

  /** The x of frame f's centre in CSS pixels, and back. */
  x(f) { return PAD + ((f + 0.5) / Math.max(1, this.frames)) * (this.width - 2 * PAD); }
  frameAt(x) {
    const f = Math.floor(((x - PAD) / (this.width - 2 * PAD)) * this.frames);
    return Math.max(0, Math.min(this.frames - 1, f));
  }
  get width() { return this.canvas.clientWidth || 600; }

  #pos(e) {
    const r = this.canvas.getBoundingClientRect();
    return { x: e.clientX - r.left, y: e.clientY - r.top };
  }

  #down(e) {
    if (!this.frames) return;
    const { x, y } = this.#pos(e);
    this.canvas.setPointerCapture(e.pointerId);
    if (y < RULER) {
      this.drag = { scrub: true };
      this.onScrub(this.frameAt(x));
    } else {
      this.drag = { x, first: this.frameAt(x), last: this.frameAt(x), moved: false, remove: e.shiftKey || e.altKey };
    }
  }

  #move(e) {
    const { x } = this.#pos(e);
    this.hover = this.frames ? this.frameAt(x) : -1;
    const d = this.drag;
    if (d?.scrub) this.onScrub(this.frameAt(x));
    else if (d) {
      if (Math.abs(x - d.x) > 4) d.moved = true;
      d.last = this.frameAt(x);
    }
    this.draw();
  }

  #up(e) {
    const d = this.drag;
    this.drag = null;
    if (!d || d.scrub) return;
    const { x } = this.#pos(e);
    d.last = this.frameAt(x);
    if (d.moved) this.onRange(Math.min(d.first, d.last), Math.max(d.first, d.last), d.remove);
    else this.onKey(d.first);
    this.draw();
  }

  draw() {
    const ctx = this.ctx, dpr = this.dpr, W = this.width, H = RULER + LANE + PAD;
    if (this.canvas.width !== Math.round(W * dpr)) this.canvas.width = Math.round(W * dpr);
    ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
    ctx.fillStyle = C.bg;
    ctx.fillRect(0, 0, W, H);
    if (!this.frames) return;
    const F = this.frames, fw = (W - 2 * PAD) / F, top = RULER, x0 = (f) => PAD + f * fw;
    // Ruler: a tick every `step` frames.
    ctx.font = '11px system-ui, sans-serif';
    ctx.textBaseline = 'top';
    const step = niceStep(F, (W - 2 * PAD) / 60);
    ctx.fillStyle = C.dim;
    for (let f = 0; f < F; f += step) {
      ctx.fillRect(Math.round(x0(f)), RULER - 6, 1, 6);
      ctx.fillText(String(f), x0(f) + 2, 3);
    }
    ctx.fillStyle = C.lane;
    ctx.fillRect(PAD, top, W - 2 * PAD, LANE);
    const keys = this.keys;
    if (keys.length) {
      ctx.fillStyle = C.outside;  // before the first key and after the last: as in the take
      ctx.fillRect(PAD, top, x0(keys[0]) - PAD, LANE);
      ctx.fillRect(x0(keys[keys.length - 1] + 1), top, W - PAD - x0(keys[keys.length - 1] + 1), LANE);
    }
    // Gaps, with their length.
    ctx.textBaseline = 'middle';
    ctx.textAlign = 'center';
    for (const g of this.gaps) {
      const a = x0(g.startKey + 1), b = x0(g.target);
      ctx.fillStyle = g.usable ? C.gap : C.bad;
      ctx.fillRect(a, top + 4, b - a, LANE - 8);
      if (g.warning && g.usable) {
        ctx.strokeStyle = C.warn;
        ctx.lineWidth = 1.5;
        ctx.strokeRect(a + 0.75, top + 4.75, b - a - 1.5, LANE - 9.5);
      }
      const label = g.usable ? String(g.length) : `${g.length}!`;
      if (b - a > ctx.measureText(label).width + 4) {
        ctx.fillStyle = '#111';
        ctx.fillText(label, (a + b) / 2, top + LANE / 2);
      }
    }
    ctx.textAlign = 'left';
    // Keys (one mark per pixel column at most).
    ctx.fillStyle = C.key;
    let last = -1;
    for (let i = 0; i < keys.length; ++i) {
      const a = Math.floor(x0(keys[i]));
      let j = i;
      while (j + 1 < keys.length && keys[j + 1] === keys[j] + 1) ++j;  // a run of keys: one block
      const b = Math.max(a + 2, x0(keys[j] + 1));
      if (b > last) ctx.fillRect(Math.max(a, last), top, b - Math.max(a, last), LANE);
      last = b;
      i = j;
    }
    // The frames the last result generated: a thin line under the lane.
    if (this.filled && this.filled.length === F) {
      ctx.fillStyle = C.filled;
      for (let f = 0; f < F; ++f) {
        if (!this.filled[f]) continue;
        let g = f;
        while (g + 1 < F && this.filled[g + 1]) ++g;
        ctx.fillRect(x0(f), top + LANE + 2, Math.max(1, x0(g + 1) - x0(f)), 3);
        f = g;
      }
    }
    // A drag in progress.
    const d = this.drag;
    if (d && !d.scrub && d.moved) {
      const a = Math.min(d.first, d.last), b = Math.max(d.first, d.last);
      ctx.fillStyle = d.remove ? 'rgba(255,255,255,0.25)' : 'rgba(74,163,255,0.45)';
      ctx.fillRect(x0(a), top, x0(b + 1) - x0(a), LANE);
    }
    // Hover and playhead.
    if (this.hover >= 0) {
      ctx.fillStyle = 'rgba(255,255,255,0.35)';
      ctx.fillRect(Math.round(this.x(this.hover)), 0, 1, top + LANE);
      ctx.fillStyle = C.text;
      ctx.textBaseline = 'top';
      const label = `frame ${this.hover}`;
      const tx = Math.min(W - ctx.measureText(label).width - 4, this.x(this.hover) + 4);
      ctx.fillText(label, tx, top + LANE + 4 > H - 10 ? top + 2 : top + LANE + 4);
    }
    ctx.fillStyle = C.head;
    ctx.fillRect(Math.round(this.x(this.frame)) - 1, 0, 2, top + LANE);
  }
}

/** A round step (1, 2, 5, 10, ...) of at least `frames / ticks` frames. */
function niceStep(frames, ticks) {
  const raw = Math.max(1, frames / Math.max(1, ticks));
  const p = Math.pow(10, Math.floor(Math.log10(raw)));
  for (const m of [1, 2, 5, 10]) if (m * p >= raw) return m * p;
  return 10 * p;
}
