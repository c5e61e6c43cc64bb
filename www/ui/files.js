// Files: the file picker and drag-and-drop for the user's own GLB / VRM /
// glTF / BVH / VRMA, and fetching the bundled assets, both with progress.
// The bytes go to `onBytes(kind, bytes, name)` (async; it throws a message
// the page shows).
import { showError, showInfo, errorText } from './messages.js';

export const TAKE_EXT = ['bvh', 'vrma'];
export const AVATAR_EXT = ['glb', 'gltf', 'vrm'];

function progressBar() { return document.getElementById('progress'); }

/** Which kind of file `name` is by its extension: 'avatar', 'take', or throws a clear message. */
export function kindOf(name) {
  const ext = name.includes('.') ? name.split('.').pop().toLowerCase() : '';
  if (TAKE_EXT.includes(ext)) return 'take';
  if (AVATAR_EXT.includes(ext)) return 'avatar';
  throw new Error(`${name}: unsupported file type${ext ? ` '.${ext}'` : ''} (open a GLB, glTF, VRM avatar or a BVH, VRMA take)`);
}

function readWithProgress(file) {
  const progress = progressBar();
  return new Promise((resolve, reject) => {
    const r = new FileReader();
    progress.hidden = false;
    progress.value = 0;
    r.onprogress = (e) => { if (e.lengthComputable) progress.value = e.loaded / e.total; };
    r.onload = () => { progress.value = 1; resolve(new Uint8Array(r.result)); };
    r.onerror = () => reject(new Error(`${file.name}: the browser could not read the file`));
    r.readAsArrayBuffer(file);
  });
}

/** Fetches `url` showing download progress; resolves to its bytes. */
export async function fetchWithProgress(url, label) {
  const progress = progressBar();
  const res = await fetch(url);
  if (!res.ok) throw new Error(`${label}: HTTP ${res.status} for ${url}`);
  const total = Number(res.headers.get('content-length')) || 0;
  if (!res.body || !total) return new Uint8Array(await res.arrayBuffer());
  progress.hidden = false;
  const reader = res.body.getReader();
  const out = new Uint8Array(total);
  let at = 0;
  for (;;) {
    const { done, value } = await reader.read();
    if (done) break;
    if (at + value.length > out.length) { // content-length lied (compression): fall back to growing
      const bigger = new Uint8Array(Math.max(out.length * 2, at + value.length));
      bigger.set(out.subarray(0, at));
      return finishGrowing(reader, bigger, at, value);
    }
    out.set(value, at);
    at += value.length;
    progress.value = at / total;
  }
  progress.hidden = true;
  return out.subarray(0, at);
}

async function finishGrowing(reader, buf, at, first) {
  buf.set(first, at);
  at += first.length;
  for (;;) {
    const { done, value } = await reader.read();
    if (done) break;
    if (at + value.length > buf.length) {
      const bigger = new Uint8Array(Math.max(buf.length * 2, at + value.length));
      bigger.set(buf.subarray(0, at));
      buf = bigger;
    }
    buf.set(value, at);
    at += value.length;
  }
  progressBar().hidden = true;
  return buf.subarray(0, at);
}

/** Reads the user's `file` and hands it to `onBytes`; shows any error. */
export async function loadFile(file, onBytes) {
  try {
    const kind = kindOf(file.name);
    showInfo(`Reading ${file.name} (${(file.size / 1e6).toFixed(1)} MB)…`);
    const bytes = await readWithProgress(file);
    await onBytes(kind, bytes, file.name);
  } catch (e) {
    showError(errorText(e));
  } finally {
    progressBar().hidden = true;
  }
}

/** Wires the file input and drag-and-drop on `dropTarget`. */
export function setupFiles(dropTarget, onBytes) {
  const input = document.getElementById('file');
  input.addEventListener('change', async () => {
    const files = [...input.files];
    input.value = '';
    for (const f of files) await loadFile(f, onBytes); // one at a time: avatar, then take
  });
  const drop = document.getElementById('drop');
  dropTarget.addEventListener('dragover', (e) => { e.preventDefault(); drop.hidden = false; });
  dropTarget.addEventListener('dragleave', () => { drop.hidden = true; });
  dropTarget.addEventListener('drop', async (e) => {
    e.preventDefault();
    drop.hidden = true;
    for (const f of [...e.dataTransfer.files]) await loadFile(f, onBytes);
  });
}
