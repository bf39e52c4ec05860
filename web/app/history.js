// Undo and redo: a line of states, the present one among them. Any state will do (the page
// keeps its keys and the version of the Worker's clip); states that leave the line, past the
// limit or on a new change after undoing, are handed to onDrop, so that what they hold
// elsewhere (the Worker's snapshots) can be freed.

export class History {
  #states = [];
  #at = -1;

  /** limit: the most states kept (the present included); onDrop(states) gets the ones let go. */
  constructor({ limit = 200, onDrop = () => {} } = {}) {
    this.limit = Math.max(2, limit);
    this.onDrop = onDrop;
  }

  /** Starts again from `state` (a new clip): nothing to undo or redo. */
  reset(state) {
    const dropped = this.#states;
    this.#states = [state];
    this.#at = 0;
    this.#drop(dropped);
  }

  /** A change: `state` becomes the present; what could be redone is let go. */
  push(state) {
    const dropped = this.#states.splice(this.#at + 1);
    this.#states.push(state);
    if (this.#states.length > this.limit) dropped.push(...this.#states.splice(0, this.#states.length - this.limit));
    this.#at = this.#states.length - 1;
    this.#drop(dropped);
  }

  get present() { return this.#states[this.#at] ?? null; }
  get canUndo() { return this.#at > 0; }
  get canRedo() { return this.#at < this.#states.length - 1; }

  /** The state before the present (which it becomes), or null. */
  undo() {
    if (!this.canUndo) return null;
    return this.#states[--this.#at];
  }

  /** The state after the present (which it becomes), or null. */
  redo() {
    if (!this.canRedo) return null;
    return this.#states[++this.#at];
  }

  /** Every state kept, oldest first. */
  states() { return [...this.#states]; }

  #drop(states) {
    if (states.length) this.onDrop(states);
  }
}
