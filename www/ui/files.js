// File picker and drag-and-drop: reads the file with progress, then hands the
// bytes to the app as an avatar (glTF, GLB, VRM) or a take (BVH, VRMA).
import { showError, showInfo, errorText } from './messages.js';

const TAKE_EXT = ['bvh', 'vrma'];
const AVATAR_EXT = ['glb', 'gltf', 'vrm'];

function readWithProgress(file, progress) {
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

/** Loads `file` into `app`; `onLoaded(kind, info)` runs on success. */
export async function loadFile(app, file, onLoaded) {
  const progress = document.getElementById('progress');
  const ext = file.name.split('.').pop().toLowerCase();
  try {
    if (![...TAKE_EXT, ...AVATAR_EXT].includes(ext)) {
      throw new Error(`${file.name}: unsupported file type '.${ext}' (use GLB, glTF, VRM, BVH or VRMA)`);
    }
    showInfo(`Reading ${file.name} (${(file.size / 1e6).toFixed(1)} MB)…`);
    const bytes = await readWithProgress(file, progress);
    showInfo(`Parsing ${file.name}…`);
    await new Promise((r) => requestAnimationFrame(() => r())); // let the message paint
    const kind = TAKE_EXT.includes(ext) ? 'take' : 'avatar';
    const info = kind === 'take' ? app.load_take(bytes, file.name) : app.load_avatar(bytes, file.name);
    showInfo(`Loaded ${kind} ${info.name} (${info.format})`);
    onLoaded(kind, info);
  } catch (e) {
    showError(errorText(e));
  } finally {
    progress.hidden = true;
  }
}

/** Wires the file input and drag-and-drop on `dropTarget`. */
export function setupFiles(app, dropTarget, onLoaded) {
  const input = document.getElementById('file');
  input.addEventListener('change', () => {
    for (const f of input.files) loadFile(app, f, onLoaded);
    input.value = '';
  });
  const drop = document.getElementById('drop');
  dropTarget.addEventListener('dragover', (e) => { e.preventDefault(); drop.hidden = false; });
  dropTarget.addEventListener('dragleave', () => { drop.hidden = true; });
  dropTarget.addEventListener('drop', (e) => {
    e.preventDefault();
    drop.hidden = true;
    for (const f of e.dataTransfer.files) loadFile(app, f, onLoaded);
  });
}
