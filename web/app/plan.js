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

/** Default keys of a clip: the first 10 frames as context, then a key every 40 frames (at most ~600 frames in). */
export function defaultKeys(frames, context = 10) {
  const flags = new Uint8Array(frames);
  flags.fill(1, 0, Math.min(context, frames));
  for (let f = 40; f < Math.min(frames, 641); f += 40) flags[f] = 1;
  return flags;
}

const range = (a, b) => (a === b ? `${a}` : `${a}–${b}`);

/**
 * What the in-between of `keys` (increasing frame numbers) will do: { gaps, issues, filled }.
 * gaps: { startKey, target, length, usable, reason }; a gap the method cannot fill is not
 * usable (it stays as in the take) and says why. issues: { level: 'error' | 'warn' | 'info',
 * text, gap? } for the page. filled: how many frames will be generated.
 *   method   'silk', 'interp' or 'zero'; only SILK has the limits below
 *   context  the model's context frames (10); maxGap the longest gap SILK fills (120)
 */
export function planGaps(keys, frames, { method = 'silk', context = 10, maxGap = 120 } = {}) {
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
    const name = `gap ${g.startKey}→${g.target} (${g.length} frame${g.length === 1 ? '' : 's'})`;
    if (method === 'silk' && g.length > maxGap) {
      g.usable = false;
      g.reason = `longer than ${maxGap}, the most SILK fills`;
      issues.push({ level: 'error', gap: g, text: `The ${name} is longer than ${maxGap} frames, the most SILK fills: it stays as in the take. Add a key inside it, or use interpolation.` });
      continue;
    }
    filled += g.length;
    if (method !== 'silk') continue;
    const first = g.startKey - context + 1;
    if (first < 0) {
      g.reason = `only ${g.startKey + 1} context frames`;
      issues.push({ level: 'warn', gap: g, text: `The ${name} has only ${g.startKey + 1} frame${g.startKey ? 's' : ''} up to its first key; SILK reads ${context} context frames, so frame 0 stands in for the ${-first} missing.` });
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
