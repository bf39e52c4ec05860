// What the page accepts as a BVH file, checked before anything is decoded (in the Worker): a
// size limit, and a look at the first bytes for binary content. The core's own reader checks
// everything else (and refuses absurd frame counts before allocating).

/** The largest BVH the page loads (the Bandai Namco takes are 0.1-1 MB). */
export const maxBytes = 64 * 1024 * 1024;

const mib = (n) => `${(n / 1024 / 1024).toFixed(n < 10 * 1024 * 1024 ? 1 : 0)} MiB`;

/** Throws an Error saying why a file of `size` bytes is refused, if it is. */
export function checkSize(name, size) {
  if (size === 0) throw new Error(`${name}: the file is empty`);
  if (size > maxBytes)
    throw new Error(`${name} is ${mib(size)}: the page loads BVH files up to ${mib(maxBytes)}. Cut the take into shorter files (or use the command-line tool).`);
}

/**
 * Throws when `head` (the first bytes of a file, a Uint8Array) is not text (a NUL byte, many
 * control characters); returns the encoding to decode it with ('utf-8', else 'windows-1252').
 */
export function checkText(name, head) {
  let control = 0;
  for (let i = 0; i < head.length; ++i) {
    const b = head[i];
    if (b === 0) throw new Error(`${name} is not a BVH file: it holds binary data (a zero byte at offset ${i}). A BVH file is text that starts with HIERARCHY.`);
    if (b < 32 && b !== 9 && b !== 10 && b !== 13 && b !== 12) ++control;
  }
  if (control > head.length / 100 + 2)
    throw new Error(`${name} is not a BVH file: it holds binary data (${control} control characters in its first ${head.length} bytes). A BVH file is text that starts with HIERARCHY.`);
  try {
    new TextDecoder('utf-8', { fatal: true }).decode(head, { stream: true });  // a cut last character is fine
    return 'utf-8';
  } catch {
    return 'windows-1252';  // text, but not UTF-8: an old exporter's 8-bit names
  }
}
