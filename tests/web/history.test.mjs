// The app's undo line (web/app/history.js): undo and redo walk it, a change after undoing lets
// the undone states go, the limit lets the oldest go, and every state let go is handed over
// once (the page frees the Worker's snapshots by it).
import assert from 'node:assert/strict';
import { test } from 'node:test';

import { History } from '../../web/app/history.js';

test('undo and redo walk the states; a change after undoing drops what could be redone', () => {
  const dropped = [];
  const h = new History({ onDrop: (states) => dropped.push(...states) });
  h.reset('a');
  assert.equal(h.canUndo, false);
  assert.equal(h.undo(), null);
  h.push('b');
  h.push('c');
  assert.equal(h.present, 'c');
  assert.equal(h.undo(), 'b');
  assert.equal(h.undo(), 'a');
  assert.equal(h.undo(), null, 'nothing before the first state');
  assert.equal(h.present, 'a');
  assert.equal(h.canRedo, true);
  assert.equal(h.redo(), 'b');
  h.push('d');
  assert.deepEqual(dropped, ['c'], 'the state that could be redone is let go');
  assert.equal(h.canRedo, false);
  assert.equal(h.redo(), null);
  assert.deepEqual(h.states(), ['a', 'b', 'd']);
});

test('the limit lets the oldest states go; reset lets every state go', () => {
  const dropped = [];
  const h = new History({ limit: 3, onDrop: (states) => dropped.push(...states) });
  h.reset(0);
  for (let i = 1; i <= 5; ++i) h.push(i);
  assert.deepEqual(h.states(), [3, 4, 5]);
  assert.deepEqual(dropped, [0, 1, 2]);
  assert.equal(h.undo(), 4);
  assert.equal(h.undo(), 3);
  assert.equal(h.canUndo, false);
  h.limit = 2;  // a longer clip: fewer snapshots fit
  h.redo();
  h.push(6);
  assert.deepEqual(h.states(), [4, 6]);
  assert.deepEqual(dropped, [0, 1, 2, 5, 3], 'the undone state goes, and a lower limit lets the oldest go at the next change');
  h.reset('new clip');
  assert.deepEqual(dropped, [0, 1, 2, 5, 3, 4, 6]);
  assert.deepEqual(h.states(), ['new clip']);
  assert.equal(h.canUndo || h.canRedo, false);
});
