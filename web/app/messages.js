// The page's messages (errors, warnings, notes) and its status line.

export class Messages {
  constructor(list, status) {
    this.list = list;
    this.status = status;
    this.notes = { file: [], keys: [], edit: [] };  // messages by source: a new file clears only its own
  }

  /** Replaces the messages of one source ('file', 'keys' or 'edit'): [{ level, text }]. */
  set(source, items) {
    if (!items.length && !this.notes[source].length) return;  // no change: the list is not redrawn (a drag clears it at every step)
    this.notes[source] = items;
    this.#render();
  }

  add(source, level, text) {
    this.notes[source] = [...this.notes[source], { level, text }];
    this.#render();
  }

  #render() {
    const items = [...this.notes.file, ...this.notes.edit, ...this.notes.keys];
    this.list.replaceChildren(...items.map(({ level, text }) => {
      const li = document.createElement('li');
      li.className = level;
      li.dataset.level = level;
      li.textContent = text;
      return li;
    }));
  }

  setStatus(text, busy = false) {
    this.status.textContent = text;
    this.status.classList.toggle('busy', busy);
  }
}
