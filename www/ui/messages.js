// One message line under the page: errors stay until the next action.
const el = () => document.getElementById('message');

/** Shows an error (the reader's own text names the file and the place). */
export function showError(text) {
  const m = el();
  m.textContent = text;
  m.className = 'error';
}

/** Shows a short information line. */
export function showInfo(text) {
  const m = el();
  m.textContent = text;
  m.className = 'info';
}

/** The message text of anything thrown (a JS Error from the wasm layer, or a string). */
export function errorText(e) {
  return e && e.message ? e.message : String(e);
}
