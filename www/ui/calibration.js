// Calibration cache: the fitted body surface of an avatar, as the JSON
// document `app.calibrate()` returns, kept in IndexedDB under the avatar
// file's SHA-256 so that a second visit skips the fit.
const DB = 'selftouch';
const STORE = 'calibrations';

function openDb() {
  return new Promise((resolve, reject) => {
    if (!('indexedDB' in window)) { reject(new Error('no IndexedDB')); return; }
    const req = indexedDB.open(DB, 1);
    req.onupgradeneeded = () => req.result.createObjectStore(STORE);
    req.onsuccess = () => resolve(req.result);
    req.onerror = () => reject(req.error);
  });
}

function request(db, mode, f) {
  return new Promise((resolve, reject) => {
    const tx = db.transaction(STORE, mode);
    const req = f(tx.objectStore(STORE));
    req.onsuccess = () => resolve(req.result);
    req.onerror = () => reject(req.error);
  });
}

/** The cached calibration JSON for `sha256`, or null (also when IndexedDB fails). */
export async function cachedCalibration(sha256) {
  try {
    const db = await openDb();
    try { return (await request(db, 'readonly', (s) => s.get(sha256))) ?? null; } finally { db.close(); }
  } catch { return null; }
}

/** Stores `json` under `sha256`; returns whether it was stored. */
export async function storeCalibration(sha256, json) {
  try {
    const db = await openDb();
    try { await request(db, 'readwrite', (s) => s.put(json, sha256)); return true; } finally { db.close(); }
  } catch { return false; }
}

/** Removes every cached calibration (tests, and the "recalibrate" path). */
export async function clearCalibrations() {
  try {
    const db = await openDb();
    try { await request(db, 'readwrite', (s) => s.clear()); } finally { db.close(); }
  } catch { /* nothing cached */ }
}

/**
 * Gives the loaded avatar (its `info` from `load_avatar`) its calibration:
 * the cached one when present and valid, else a fresh fit (then cached).
 * Returns `{ source: 'cached' | 'calibrated' | 'none', ms }`.
 */
export async function calibrateWithCache(app, info, onProgress) {
  const t0 = performance.now();
  if (!info.sha256) return { source: 'none', ms: 0 };
  const cached = await cachedCalibration(info.sha256);
  if (cached) {
    try {
      app.apply_calibration(cached);
      return { source: 'cached', ms: performance.now() - t0 };
    } catch (e) {
      console.warn(`cached calibration refused, recalibrating: ${e.message}`);
    }
  }
  onProgress?.(`Calibrating ${info.name}: fitting the body surface to ${info.vertices} vertices…`);
  await new Promise((r) => requestAnimationFrame(() => setTimeout(r, 0))); // let the message paint
  const json = app.calibrate();
  await storeCalibration(info.sha256, json);
  return { source: 'calibrated', ms: performance.now() - t0 };
}
