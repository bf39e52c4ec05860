// Keys as the page holds them (a flag per frame) and the words for the core's plan: which
// gaps the in-between will fill and what the model cannot use, explained, never dropped in
// silence. The core parses keys and plans gaps (silk.parseKeys, silk.plan, in the Worker);
// these pure functions only convert and word, for the page, the timeline and the tests.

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
 * Default keys of a clip of `fps` frames per second: its first `context` frames as SILK's
 * context (the limits' context in the clip's frames, 1/3 s), then a key every 4/3 s (40
 * frames at 30 fps), so that the first gap lasts 1 s, up to ~21 s in. On the clip's time, so
 * that a 120 fps take gets the keys a 30 fps one does.
 */
export function defaultKeys(frames, context, fps) {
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
 * The page's messages for the core's plan (silk.plan, in the Worker) of `keys`: { gaps,
 * issues, filled }. gaps are the plan's, with `warning` set where SILK's context is short or
 * reads frames that are not keys (the timeline outlines those); issues are { level: 'error' |
 * 'warn' | 'info', text, gap? }. `plan` is null for fewer than two keys. Every decision is the
 * core's; this only words it, in the clip's frames and seconds (fps).
 */
export function planMessages(keys, plan, { method = 'silk', fps = 30 } = {}) {
  const issues = [];
  if (keys.length < 2 || !plan) {
    issues.push({ level: 'info', text: keys.length ? 'One key: click another frame to make a gap to fill.' : 'No keys: click frames on the timeline (or drag over a range) to make keys.' });
    return { gaps: [], issues, filled: 0 };
  }
  const { context, maxGap } = plan.limits;
  const gaps = plan.gaps.map((g) => ({ ...g, warning: '' }));
  if (!gaps.length) issues.push({ level: 'info', text: 'Every key is next to the one before: there is no gap to fill. Click a frame further on.' });
  for (const g of gaps) {
    const name = `gap ${g.startKey}→${g.target} (${frameSpan(g.length, fps)})`;
    if (!g.usable) {
      const limit = `${maxGap} frames (${seconds(maxGap / fps)})`;
      issues.push({ level: 'error', gap: g, text: `The ${name} is longer than ${limit}, the most SILK fills: it stays as in the take. Add a key inside it, or use interpolation.` });
      continue;
    }
    if (method !== 'silk') continue;
    if (g.contextBeforeClip > 0) {
      g.warning = `only ${g.startKey + 1} context frames`;
      issues.push({ level: 'warn', gap: g, text: `The ${name} has only ${g.startKey + 1} frame${g.startKey ? 's' : ''} up to its first key; SILK reads ${context} context frames (${seconds(context / fps)}), so frame 0 stands in for the ${g.contextBeforeClip} missing.` });
    }
    const unknown = g.contextNotKeys;
    if (unknown.length) {
      g.warning ||= `${unknown.length} context frames are not keys`;
      issues.push({ level: 'warn', gap: g, text: `The ${name}: ${unknown.length} of its ${Math.min(context, g.startKey + 1)} context frames (${range(unknown[0], unknown[unknown.length - 1])}) are not keys, so SILK reads the take's own frames there. Drag over them on the timeline to make them context frames.` });
    }
  }
  if (gaps.length) {
    const usable = gaps.length - plan.unusable, filled = plan.filled;
    issues.unshift({ level: 'info', text: `${usable} gap${usable === 1 ? '' : 's'} to fill, ${filled} frame${filled === 1 ? '' : 's'} in all${plan.unusable ? ` (${plan.unusable} left as in the take)` : ''}.` });
  }
  return { gaps, issues, filled: plan.filled };
}
