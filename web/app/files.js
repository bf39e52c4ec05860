// Getting a file from the user: the file picker, and drag-and-drop anywhere on the page. The
// File object goes to the Worker as it is: nothing is read on the page's thread.

export function watchFiles({ input, dropHint, onFile }) {
  input.addEventListener('change', () => {
    const file = input.files?.[0];
    input.value = '';  // the same file again must fire change again
    if (file) onFile(file);
  });
  let depth = 0;
  const hasFiles = (e) => [...(e.dataTransfer?.types ?? [])].includes('Files');
  document.addEventListener('dragenter', (e) => {
    if (!hasFiles(e)) return;
    e.preventDefault();
    ++depth;
    dropHint.hidden = false;
  });
  document.addEventListener('dragover', (e) => {
    if (!hasFiles(e)) return;
    e.preventDefault();
    e.dataTransfer.dropEffect = 'copy';
  });
  document.addEventListener('dragleave', () => {
    if (--depth <= 0) {
      depth = 0;
      dropHint.hidden = true;
    }
  });
  document.addEventListener('drop', (e) => {
    e.preventDefault();
    depth = 0;
    dropHint.hidden = true;
    const file = e.dataTransfer?.files?.[0];
    if (file) onFile(file);
  });
}
