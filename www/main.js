// selftouch page: loads the wasm app, wires the UI modules, runs the frame loop.
// `window.selftouch.status()` returns the status JSON; `firstFrameMs` is the
// time from navigation start to the first rendered frame.
import { showError, showInfo, errorText } from './ui/messages.js';
import { setupFiles } from './ui/files.js';
import { Timeline } from './ui/timeline.js';
import { setupOrbit } from './ui/orbit.js';
import { Metrics } from './ui/metrics.js';
import { setupExport } from './ui/export.js';

const selftouch = { status: () => null, firstFrameMs: null, app: null, error: null };
window.selftouch = selftouch;

function fillSelect(select, items, selected) {
  select.replaceChildren();
  for (const it of items) {
    const o = document.createElement('option');
    o.value = it.name;
    o.textContent = it.label || it.name;
    o.disabled = !!it.disabled;
    o.selected = it.name === selected;
    select.append(o);
  }
}

function showInfoList(status) {
  const dl = document.getElementById('info-list');
  const rows = [];
  if (status.avatar) rows.push(['avatar', `${status.avatar.name} (${status.avatar.format}), ${status.avatar.joints} joints, ${status.avatar.mappedBones} bones mapped, ${status.avatar.vertices} vertices`]);
  if (status.take) rows.push(['take', `${status.take.name} (${status.take.format}), ${status.take.frames} frames at ${status.take.fps.toFixed(0)} fps`]);
  const warnings = [...(status.avatar?.warnings || []), ...(status.take?.warnings || [])];
  if (warnings.length) rows.push(['notes', warnings.slice(0, 5).join('; ')]);
  dl.replaceChildren(...rows.flatMap(([k, v]) => {
    const dt = document.createElement('dt'); dt.textContent = k;
    const dd = document.createElement('dd'); dd.textContent = v;
    return [dt, dd];
  }));
}

async function start() {
  let mod;
  try {
    mod = await import('./pkg/selftouch.js');
  } catch (e) {
    throw new Error(`www/pkg has not been built (run: npm run build:web): ${errorText(e)}`);
  }
  await mod.default();
  const canvas = document.getElementById('canvas');
  const fit = () => {
    const r = canvas.getBoundingClientRect();
    const dpr = window.devicePixelRatio || 1;
    return [Math.max(1, Math.round(r.width * dpr)), Math.max(1, Math.round(r.height * dpr))];
  };
  [canvas.width, canvas.height] = fit();
  const app = await mod.App.new(canvas);
  selftouch.app = app;
  selftouch.status = () => app.status();
  document.getElementById('backend').textContent = app.backend() === 'webgpu' ? 'WebGPU' : 'WebGL2';

  const presets = mod.App.presets();
  fillSelect(document.getElementById('avatar-preset'), presets.avatars.map((name) => ({ name })), 'ogre');
  fillSelect(document.getElementById('take-preset'), presets.takes.map((name) => ({ name })), 'arm-raise');
  fillSelect(document.getElementById('method'), presets.methods.map((m) => ({ name: m.name, label: m.available ? m.name : `${m.name} (not available yet)`, disabled: !m.available })), 'direct');
  document.getElementById('method-note').textContent = presets.methods.some((m) => !m.available)
    ? 'only direct works until the self-contact solver lands' : '';

  const timeline = new Timeline(app);
  const metrics = new Metrics(app);
  const refresh = () => showInfoList(app.status());
  refresh();
  setupFiles(app, document.getElementById('view'), refresh);
  setupOrbit(app, canvas);
  setupExport(app);
  const guard = (f) => { try { f(); refresh(); showInfo('OK'); } catch (e) { showError(errorText(e)); } };
  document.getElementById('avatar-preset').addEventListener('change', (e) => guard(() => app.load_preset_avatar(e.target.value)));
  document.getElementById('take-preset').addEventListener('change', (e) => guard(() => app.load_preset_take(e.target.value)));
  document.getElementById('method').addEventListener('change', (e) => guard(() => app.set_method(e.target.value)));
  new ResizeObserver(() => { const [w, h] = fit(); app.resize(w, h); }).observe(canvas);

  let last = performance.now();
  let failed = false;
  const loop = (t) => {
    const dt = Math.min(0.1, (t - last) / 1000);
    last = t;
    try {
      timeline.tick(dt);
      app.frame();
      if (selftouch.firstFrameMs === null) selftouch.firstFrameMs = performance.now();
      const s = app.status();
      timeline.show(s);
      metrics.show(s, t);
      failed = false;
    } catch (e) {
      if (!failed) showError(errorText(e)); // once per failure streak
      failed = true;
    }
    requestAnimationFrame(loop);
  };
  requestAnimationFrame(loop);
}

start().catch((e) => {
  selftouch.error = errorText(e);
  showError(selftouch.error);
});
