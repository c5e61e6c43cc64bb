// selftouch page: loads the wasm app, the default avatar (the ogre) and take
// (hand_on_belly) from pkg/assets/, calibrates (cached in IndexedDB), wires
// the UI modules and runs the frame loop.
//
// `window.selftouch`:
//   status()      plain JSON (the app's status plus the page's own errors and timings)
//   firstFrameMs  time from navigation start to the first rendered frame, ms
//   ready         a promise resolved once the defaults are loaded
//   frameTimes()  the last 240 frame times (wall time in app.frame(), ms)
//   app           the wasm App (for tests and debugging)
//   xr            the live path (www/xr.js): enter(), end(), active, setPose()… (`/?xr=emulate` emulates a Quest 3)
//   remote        the remote view's Performer / Viewer (remote.js), or null
//   vmc           the VMC stream link (vmc.js; `/?vmc`, shown when serve has --vmc-port)
//   hid           the WebHID Trackers panel (hid.js)
//   worker        the solve worker's bridge (ui/solve-bridge.js): status(), post(msg)
//
// Solve worker (ui/solve-bridge.js, solve-worker.js): the crowd (avatars after
// the first selected one) is solved in a Web Worker, drawn one frame behind;
// `/?worker=0` solves it on the main thread. `status().worker` is
// `{ enabled, avatars, solveMicros, perAvatarMicros, latencyFrames, … }`.
//
// Remote view (remote.js): `/?share` publishes the playing take to a new
// room and shows the viewer link; `/?view=ROOM` watches one; `status().remote`
// is `{ role, room, viewerUrl, framesSent, framesReceived, latencyMs, state, … }`.
import { showError, showInfo, errorText } from './ui/messages.js';
import { setupFiles, fetchWithProgress } from './ui/files.js';
import { Timeline } from './ui/timeline.js';
import { setupOrbit } from './ui/orbit.js';
import { Metrics } from './ui/metrics.js';
import { setupExport } from './ui/export.js';
import { calibrateWithCache } from './ui/calibration.js';
import { setupXr } from './xr.js';
import { CalibrationPanel, restorePerformerCalibration } from './ui/xr-calibration.js';
import { remoteRequest, startRemote } from './remote.js';
import { setupVmc } from './vmc.js';
import { setupHid } from './hid.js';
import { SolveBridge } from './ui/solve-bridge.js';

const DEFAULT_AVATAR = 'ogre.glb';
const DEFAULT_TAKE = 'hand_on_belly.bvh';
const ASSETS = 'pkg/assets';

const pageErrors = [];
const frameTimes = [];
const timings = { calibration: null, calibrationMs: null, defaultsMs: null };
let resolveReady;
const selftouch = {
  status: () => null,
  firstFrameMs: null,
  error: null,
  app: null,
  ready: new Promise((r) => { resolveReady = r; }),
  frameTimes: () => frameTimes.slice(),
  timings,
  remote: null,
  vmc: null,
  hid: null,
};
window.selftouch = selftouch;

function fillSelect(select, items, selected) {
  select.replaceChildren();
  for (const it of items) {
    const o = document.createElement('option');
    o.value = it.value ?? it.name;
    o.textContent = it.label || it.name;
    o.selected = o.value === selected;
    select.append(o);
  }
}

function showInfoList(status) {
  const dl = document.getElementById('info-list');
  const rows = [];
  if (status.avatar) rows.push(['avatar', `${status.avatar.name} (${status.avatar.format}), ${status.avatar.joints} joints, ${status.avatar.mappedBones} bones mapped, ${status.avatar.vertices} vertices, body: ${status.avatar.body}`]);
  if (status.take) rows.push(['take', `${status.take.name} (${status.take.format}), ${status.take.frames} frames at ${status.take.fps.toFixed(0)} fps`]);
  const warnings = [...(status.avatar?.warnings || []), ...(status.take?.warnings || [])];
  if (warnings.length) rows.push(['notes', warnings.slice(0, 5).join('; ')]);
  dl.replaceChildren(...rows.flatMap(([k, v]) => {
    const dt = document.createElement('dt'); dt.textContent = k;
    const dd = document.createElement('dd'); dd.textContent = v;
    return [dt, dd];
  }));
}

function showLegend(status) {
  const parts = ['performer'];
  if (status.directView) parts.push('direct');
  parts.push(status.avatars > 1 ? `${status.method} ×${status.avatars}` : status.method);
  if (status.worker?.avatars) parts.push(`${status.worker.avatars} in the worker, ≥ 1 frame behind`);
  document.getElementById('legend').textContent = parts.join(' · ');
}

const paint = () => new Promise((r) => requestAnimationFrame(() => setTimeout(r, 0)));

async function start() {
  const t0 = performance.now();
  let mod;
  try {
    mod = await import('./pkg/selftouch.js');
  } catch (e) {
    throw new Error(`www/pkg has not been built (run: npm run build:web): ${errorText(e)}`);
  }
  showInfo('Starting the wasm module…');
  await mod.default();
  const canvas = document.getElementById('canvas');
  const fit = () => {
    const r = canvas.getBoundingClientRect();
    const dpr = window.devicePixelRatio || 1;
    return [Math.max(1, Math.round(r.width * dpr)), Math.max(1, Math.round(r.height * dpr))];
  };
  [canvas.width, canvas.height] = fit();
  // `?backend=webgl2` (what the WebXR path needs) or `?backend=webgpu`; default: WebGPU when
  // available, WebGL2 with `?xr=emulate` (the headset draw needs the layer on the app's WebGL2 context).
  const query = new URLSearchParams(location.search);
  const wantBackend = query.get('backend') ?? (query.get('xr') === 'emulate' ? 'webgl2' : null);
  const app = await (wantBackend ? mod.App.new_with_backend(canvas, wantBackend) : mod.App.new(canvas));
  selftouch.app = app;
  // --- solve worker (ui/solve-bridge.js) ---
  const bridge = new SolveBridge(app, {
    enabled: new URLSearchParams(location.search).get('worker') !== '0',
    onError: (text) => { pageErrors.push(text); showError(text); },
  });
  selftouch.worker = bridge;
  // --- end solve worker ---
  selftouch.status = () => {
    const s = app.status();
    s.errors = [...s.errors, ...pageErrors];
    s.calibration = timings.calibration;
    s.remote = selftouch.remote ? selftouch.remote.status(app.remote_status()) : null;
    s.vmc = selftouch.vmc ? selftouch.vmc.status(app.remote_status()) : null;
    s.hid = selftouch.hid ? selftouch.hid.status() : null;
    s.worker = bridge.status();
    return s;
  };
  const remoteReq = remoteRequest();
  const viewer = remoteReq?.role === 'viewer';
  if (viewer) {
    // The stream carries the performer: no take picker, no timeline.
    document.getElementById('take-preset').closest('label').hidden = true;
    document.getElementById('timeline').hidden = true;
    document.getElementById('share').hidden = true;
  }
  document.getElementById('backend').textContent = app.backend() === 'webgpu' ? 'WebGPU' : 'WebGL2';

  // Presets: the bundled asset files, then the generated avatars and synthesised takes.
  let index = { avatars: [], takes: [] };
  try {
    const res = await fetch(`${ASSETS}/index.json`);
    if (res.ok) index = await res.json();
  } catch { /* no bundled assets: generated presets only */ }
  const presets = mod.App.presets();
  const avatarItems = [...index.avatars.map((f) => ({ name: f, value: `file:${f}` })), ...presets.avatars.map((n) => ({ name: `${n} (generated)`, value: `gen:${n}` }))];
  const takeItems = [...index.takes.map((f) => ({ name: f, value: `file:${f}` })), ...presets.takes.map((n) => ({ name: `${n} (synthesised)`, value: `gen:${n}` }))];
  const hasDefaults = index.avatars.includes(DEFAULT_AVATAR) && index.takes.includes(DEFAULT_TAKE);
  fillSelect(document.getElementById('avatar-preset'), avatarItems, hasDefaults ? `file:${DEFAULT_AVATAR}` : 'gen:ogre');
  fillSelect(document.getElementById('take-preset'), takeItems, hasDefaults ? `file:${DEFAULT_TAKE}` : `gen:${presets.takes[0]}`);
  fillSelect(document.getElementById('method'), presets.methods.map((m) => ({ name: m.name })), 'egocentric');

  const refresh = () => { const s = selftouch.status(); showInfoList(s); showLegend(s); };

  // Loading: avatars are calibrated (cached by content hash) right after they load.
  const loadBytes = async (kind, bytes, name) => {
    showInfo(`Parsing ${name}…`);
    await paint();
    if (kind === 'take') {
      const info = app.load_take(bytes, name);
      showInfo(`Loaded take ${info.name} (${info.format}, ${info.frames} frames)`);
    } else {
      const info = app.load_avatar(bytes, name);
      const c = await calibrateWithCache(app, info, showInfo);
      timings.calibration = c.source;
      timings.calibrationMs = c.ms;
      showInfo(`Loaded avatar ${info.name} (${info.format}); body surface ${c.source === 'cached' ? 'from the cache' : `fitted in ${c.ms.toFixed(0)} ms`}`);
    }
    refresh();
  };
  const loadPreset = async (kind, value) => {
    const [src, name] = [value.slice(0, value.indexOf(':')), value.slice(value.indexOf(':') + 1)];
    if (src === 'gen') {
      if (kind === 'avatar') app.load_preset_avatar(name); else app.load_preset_take(name);
      timings.calibration = kind === 'avatar' ? 'generated' : timings.calibration;
      refresh();
      return;
    }
    const dir = kind === 'avatar' ? 'avatars' : 'takes';
    showInfo(`Downloading ${name}…`);
    const bytes = await fetchWithProgress(`${ASSETS}/${dir}/${name}`, name);
    await loadBytes(kind, bytes, name);
  };

  await loadPreset('avatar', document.getElementById('avatar-preset').value);
  if (!viewer) await loadPreset('take', document.getElementById('take-preset').value);
  app.set_method('egocentric');
  timings.defaultsMs = performance.now() - t0;

  const timeline = new Timeline(app);
  const metrics = new Metrics(app);
  refresh();
  setupFiles(document.getElementById('view'), loadBytes);
  setupOrbit(app, canvas);
  setupExport(app);
  const guard = async (f) => { try { await f(); refresh(); } catch (e) { showError(errorText(e)); } };
  document.getElementById('avatar-preset').addEventListener('change', (e) => guard(() => loadPreset('avatar', e.target.value)));
  document.getElementById('take-preset').addEventListener('change', (e) => guard(() => loadPreset('take', e.target.value)));
  document.getElementById('method').addEventListener('change', (e) => guard(() => app.set_method(e.target.value)));
  document.getElementById('solve-mode').addEventListener('change', (e) => guard(() => app.set_solve_mode(e.target.value)));
  const layout = () => guard(() => app.set_layout(Number(document.getElementById('crowd').value), document.getElementById('show-direct').checked));
  document.getElementById('crowd').addEventListener('change', layout);
  document.getElementById('show-direct').addEventListener('change', layout);
  document.getElementById('show-overlays').addEventListener('change', (e) => app.set_overlays(e.target.checked));
  document.getElementById('show-elements').addEventListener('change', (e) => app.set_element_overlays(e.target.checked));
  const share = async (req) => {
    if (selftouch.remote) return;
    selftouch.remote = await startRemote(app, showInfo, req);
  };
  document.getElementById('share').addEventListener('click', () => guard(() => share({ role: 'performer', room: null, local: false, fresh: true })));
  if (remoteReq) await share(remoteReq).catch((e) => showError(`remote view: ${errorText(e)}`));
  new ResizeObserver(() => { const [w, h] = fit(); app.resize(w, h); }).observe(canvas);

  // The live path: WebXR (or the iwer emulator with /?xr=emulate) and the performer calibration.
  await restorePerformerCalibration(app);
  const calibrationPanel = new CalibrationPanel(app);
  const xr = await setupXr(app, { emulate: new URLSearchParams(location.search).get('xr') === 'emulate' });
  selftouch.xr = xr;
  // VMC in (and out) and WebHID trackers (www/vmc.js, www/hid.js).
  selftouch.hid = setupHid(app, showInfo);
  selftouch.vmc = await setupVmc(app, showInfo);

  let last = performance.now();
  let failed = false;
  let shownTake = null;
  const loop = (t) => {
    const dt = Math.min(0.1, (t - last) / 1000);
    last = t;
    try {
      // In XR the session's own frames solve and draw (www/xr.js).
      if (!xr.active) {
        timeline.tick(dt);
        const f0 = performance.now();
        app.frame();
        frameTimes.push(performance.now() - f0);
        bridge.afterFrame();
      }
      selftouch.remote?.afterFrame();
      selftouch.vmc?.afterFrame();
      if (frameTimes.length > 240) frameTimes.shift();
      if (selftouch.firstFrameMs === null) { selftouch.firstFrameMs = performance.now(); resolveReady(); bridge.start(); }
      const s = app.status();
      // A viewer's performer arrives with the stream: show it when it does.
      if ((s.take?.name ?? null) !== shownTake) { shownTake = s.take?.name ?? null; refresh(); }
      timeline.show(s);
      metrics.show(s, t);
      calibrationPanel.show(s);
      failed = false;
    } catch (e) {
      if (!failed) showError(errorText(e)); // once per failure streak
      failed = true;
    }
    requestAnimationFrame(loop);
  };
  requestAnimationFrame(loop);
  showInfo(`Ready: ${document.getElementById('legend').textContent} on ${app.backend()}`);
}

window.addEventListener('error', (e) => pageErrors.push(`page error: ${e.message}`));
window.addEventListener('unhandledrejection', (e) => pageErrors.push(`unhandled rejection: ${errorText(e.reason)}`));

start().catch((e) => {
  selftouch.error = errorText(e);
  pageErrors.push(selftouch.error);
  showError(selftouch.error);
  resolveReady();
});
