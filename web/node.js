// The package's entry under Node (the "node" condition of package.json's exports): the same
// API as silk.js, with file: URLs read from disk and relative paths taken from the working
// folder. Browsers and bundlers get silk.js, which names no Node module.
import { readFile } from 'node:fs/promises';
import { pathToFileURL } from 'node:url';

import { useFiles } from './core.js';

useFiles({
  base: pathToFileURL(`${process.cwd()}/`),
  read: async (url) => new Uint8Array(await readFile(url)),
});

export * from './silk.js';
