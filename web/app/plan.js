// Keys and gaps, without the core: which frames are keys, which gaps the in-between will fill,
// and what the model cannot use (explained, never dropped in silence). Pure functions: the page,
// the timeline and the tests share them.

/** The frame numbers whose flag is set, increasing. */
export function keyList(flags) {
  let n = 0;
  for (let f = 0; f < flags.length; ++f) n += flags[f] ? 1 : 0;
  const keys = new Int32Array(n);
  for (let f = 0, i = 0; f < flags.length; ++f) if (flags[f]) keys[i++] = f;
  return keys;
}

/** Keys as text with ranges: [0, 1, ..., 9, 40, 80] -> "0-9,40,80". */
export function formatKeys(keys) {
  const parts = [];
  for (let i = 0; i < keys.length;) {
    let j = i;
    while (j + 1 < keys.length && keys[j + 1] === keys[j] + 1) ++j;
    parts.push(j > i ? `${keys[i]}-${keys[j]}` : `${keys[i]}`);
    i = j + 1;
  }
  return parts.join(',');
}

/**
 * Key flags (Uint8Array of `frames`) from text such as "0-9,40,80" (spaces allowed, any
 * order, overlaps merged). Throws an Error that names the bad item.
 */
export function parseKeyText(text, frames) {
  const flags = new Uint8Array(frames);
  for (const raw of text.split(',')) {
    const item = raw.trim();
    if (item === '') continue;
    const m = /^(\d+)\s*(?:-\s*(\d+))?$/.exec(item);
    if (!m) throw new Error(`'${item.slice(0, 20)}' is not a frame or a range such as 0-9`);
    const a = Number(m[1]), b = m[2] === undefined ? a : Number(m[2]);
    if (b < a) throw new Error(`the range '${item}' runs backwards`);
    if (b >= frames) throw new Error(`frame ${b} is past the clip's last frame (${frames - 1})`);
    flags.fill(1, a, b + 1);
  }
  return flags;
}

/**
 * Default keys of a clip of `fps` frames per second: its first `context` frames as SILK's
 * context (10 model frames, 1/3 s), then a key every 4/3 s, so that the first gap lasts 1 s,
 * up to ~21 s in. On the clip's time, so that a 120 fps take gets the keys a 30 fps one does.
 */
export function defaultKeys(frames, context = 10, fps = 30) {
  const flags = new Uint8Array(frames);
  const step = Math.max(2, Math.round((40 * fps) / 30)), end = Math.round((640 * fps) / 30) + 1;
  flags.fill(1, 0, Math.min(context, frames));
  for (let f = step; f < Math.min(frames, end); f += step) flags[f] = 1;
  return flags;
}

const range = (a, b) => (a === b ? `${a}` : `${a}–${b}`);

/** Seconds as the page writes them: "4 s", "0.33 s", "1.3 s". */
export function seconds(s) {
  return `${Number(s.toPrecision(s >= 1 ? 3 : 2))} s`;
}

/** `n` frames and their duration: "120 frames, 4 s". */
function frameSpan(n, fps) {
  return `${n} frame${n === 1 ? '' : 's'}, ${seconds(n / fps)}`;
}

/**
 * What the in-between of `keys` (increasing frame numbers) will do: { gaps, issues, filled }.
 * gaps: { startKey, target, length, usable, reason }; a gap the method cannot fill is not
 * usable (it stays as in the take) and says why. issues: { level: 'error' | 'warn' | 'info',
 * text, gap? } for the page. filled: how many frames will be generated.
 *   method   'silk', 'interp' or 'zero'; only SILK has the limits below
 *   context  SILK's context in the clip's frames (10 model frames: round(10 × fps / 30));
 *   maxGap   the longest gap SILK fills, in the clip's frames (silk.limitsFor(clip))
 *   fps      the clip's frames per second, for the seconds the messages give
 */
export function planGaps(keys, frames, { method = 'silk', context = 10, maxGap = 120, fps = 30 } = {}) {
  const gaps = [], issues = [];
  if (keys.length < 2) {
    issues.push({ level: 'info', text: keys.length ? 'One key: click another frame to make a gap to fill.' : 'No keys: click frames on the timeline (or drag over a range) to make keys.' });
    return { gaps, issues, filled: 0 };
  }
  for (let i = 0; i + 1 < keys.length; ++i) {
    const startKey = keys[i], target = keys[i + 1], length = target - startKey - 1;
    if (length > 0) gaps.push({ startKey, target, length, usable: true, reason: '' });
  }
  if (!gaps.length) issues.push({ level: 'info', text: 'Every key is next to the one before: there is no gap to fill. Click a frame further on.' });

  // Frames the model may read as context: keys, and the frames of gaps filled before.
  let filled = 0;
  const known = (f, upTo) => {
    if (f < keys[0]) return false;
    for (const g of gaps) {
      if (g.startKey >= upTo) break;
      if (f > g.startKey && f < g.target) return g.usable;
    }
    return true;  // a key (or a frame between adjacent keys, i.e. a key)
  };
  for (const g of gaps) {
    const name = `gap ${g.startKey}→${g.target} (${frameSpan(g.length, fps)})`;
    if (method === 'silk' && g.length > maxGap) {
      g.usable = false;
      const limit = `${maxGap} frames (${seconds(maxGap / fps)})`;
      g.reason = `longer than ${limit}, the most SILK fills`;
      issues.push({ level: 'error', gap: g, text: `The ${name} is longer than ${limit}, the most SILK fills: it stays as in the take. Add a key inside it, or use interpolation.` });
      continue;
    }
    filled += g.length;
    if (method !== 'silk') continue;
    const first = g.startKey - context + 1;
    if (first < 0) {
      g.reason = `only ${g.startKey + 1} context frames`;
      issues.push({ level: 'warn', gap: g, text: `The ${name} has only ${g.startKey + 1} frame${g.startKey ? 's' : ''} up to its first key; SILK reads ${context} context frames (${seconds(context / fps)}), so frame 0 stands in for the ${-first} missing.` });
    }
    const unknown = [];
    for (let f = Math.max(0, first); f < g.startKey; ++f) if (!known(f, g.startKey)) unknown.push(f);
    if (unknown.length) {
      g.reason ||= `${unknown.length} context frames are not keys`;
      issues.push({ level: 'warn', gap: g, text: `The ${name}: ${unknown.length} of its ${Math.min(context, g.startKey + 1)} context frames (${range(unknown[0], unknown[unknown.length - 1])}) are not keys, so SILK reads the take's own frames there. Drag over them on the timeline to make them context frames.` });
    }
  }
  if (gaps.length) {
    const usable = gaps.filter((g) => g.usable).length;
    issues.unshift({ level: 'info', text: `${usable} gap${usable === 1 ? '' : 's'} to fill, ${filled} frame${filled === 1 ? '' : 's'} in all${usable < gaps.length ? ` (${gaps.length - usable} left as in the take)` : ''}.` });
  }
  return { gaps, issues, filled };
}
