// Measures the browser app (`npm run measure:web`, after `npm run build:web`):
// wasm size (raw, gzip -9), solve time per frame inside the page (median of
// the app's own per-frame timer over the default take, per method, plus the
// mean of a timed batch pass), frame time with one and with eight avatars
// with the solve worker off and on (the page's own frame loop observed:
// app.frame() wall time, the bridge's main-thread cost, the rAF interval;
// the worker's solve time per avatar and its lag), and the time from
// navigation to the first rendered frame (fresh profile, then a second
// visit with the calibration cached), on both backends.
// Prints a Markdown report and writes it with the raw figures to
// target/web-measure.{md,json}.
import { readFileSync, writeFileSync, mkdirSync } from 'node:fs';
import { gzipSync } from 'node:zlib';
import { join } from 'node:path';
import { chromium } from 'playwright-core';
import { BACKENDS, CHROMIUM, REPO, WWW, startServer, requirePkg, skipReason } from './harness.mjs';

const METHODS = ['egocentric', 'direct', 'scaled-ik'];
const FRAME_SAMPLES = Number(process.env.FRAME_SAMPLES || 90);

const median = (xs) => {
  const s = xs.filter(Number.isFinite).sort((a, b) => a - b);
  if (!s.length) return NaN;
  const m = s.length >> 1;
  return s.length % 2 ? s[m] : 0.5 * (s[m - 1] + s[m]);
};

async function measureBackend(url, backend, args) {
  const browser = await chromium.launch({ executablePath: CHROMIUM, args, headless: true });
  try {
    const context = await browser.newContext({ viewport: { width: 1200, height: 760 } });
    const page = await context.newPage();
    const errors = [];
    page.on('console', (m) => { if (m.type() === 'error') errors.push(m.text()); });
    const visit = async () => {
      await page.goto(url);
      await page.waitForFunction(() => window.selftouch && (window.selftouch.firstFrameMs !== null || window.selftouch.error), null, { timeout: 180_000 });
      const r = await page.evaluate(() => ({ error: window.selftouch.error, first: window.selftouch.firstFrameMs, ...window.selftouch.timings }));
      if (r.error) throw new Error(`${backend}: the page failed: ${r.error}`);
      return r;
    };
    const fresh = await visit();
    const cached = await visit();
    const isolated = await page.evaluate(() => window.crossOriginIsolated);
    // Solve time per frame, per method: every frame of the take once, paused.
    const solve = await page.evaluate((methods) => {
      const app = window.selftouch.app;
      document.getElementById('play').click(); // pause
      // The solve timer does not depend on the canvas size; a tiny canvas keeps
      // the software rasteriser from dominating the pass (restored below).
      const canvas = document.getElementById('canvas');
      const [w, h] = [canvas.width, canvas.height];
      app.resize(64, 36);
      const out = {};
      for (const m of methods) {
        app.set_method(m);
        const n = app.status().frameCount;
        for (let f = 0; f < n; f++) { app.seek(f); app.frame(); }
        out[m] = { perFrame: Array.from(app.series('solve')), batchMeanUs: app.time_method(m, 1) };
      }
      app.set_method('egocentric');
      app.resize(w, h);
      document.getElementById('play').click(); // play
      return out;
    }, METHODS);
    // Frame time, observed on the page's own loop (playing the take): wall
    // time inside app.frame() (main-thread solve + skinning + draw
    // submission), the solve bridge's main-thread cost (posting the input,
    // applying the worker's result), the requestAnimationFrame interval, and
    // the worker's figures; 1 and 8 egocentric avatars (direct view hidden),
    // worker off and on.
    const frames = {};
    for (const worker of [false, true]) {
      for (const count of [1, 8]) {
        frames[`${count}${worker ? 'w' : ''}`] = await page.evaluate(async ({ count, samples, worker }) => {
          const { app, worker: bridge } = window.selftouch;
          bridge.setEnabled(worker);
          app.set_layout(count, false);
          await new Promise((r) => setTimeout(r, 700));
          bridge.clearSamples();
          const intervals = [];
          let last = performance.now();
          await new Promise((resolve) => {
            const tick = () => {
              const now = performance.now();
              intervals.push(now - last);
              last = now;
              if (intervals.length > samples) resolve(); else requestAnimationFrame(tick);
            };
            requestAnimationFrame(tick);
          });
          const inFrame = window.selftouch.frameTimes().slice(-samples);
          const w = bridge.status();
          app.set_layout(1, true);
          bridge.setEnabled(true);
          return { inFrame, intervals: intervals.slice(1), worker: w };
        }, { count, samples: FRAME_SAMPLES, worker });
      }
    }
    return { backend, isolated, fresh, cached, solve, frames, consoleErrors: errors };
  } finally {
    await browser.close();
  }
}

async function main() {
  const skip = skipReason();
  if (skip) { console.log(`skipped: ${skip}`); return; }
  requirePkg();
  const wasm = readFileSync(join(WWW, 'pkg/selftouch_bg.wasm'));
  const js = readFileSync(join(WWW, 'pkg/selftouch.js'));
  const size = { wasmRaw: wasm.length, wasmGzip: gzipSync(wasm, { level: 9 }).length, jsRaw: js.length, jsGzip: gzipSync(js, { level: 9 }).length };
  const server = await startServer();
  const results = [];
  try {
    for (const [backend, args] of Object.entries(BACKENDS)) results.push(await measureBackend(server.url, backend, args));
  } finally {
    server.close();
  }
  const mb = (b) => `${(b / 1e6).toFixed(2)} MB`;
  const lines = [];
  lines.push(`## Browser app figures (tests/browser/measure.mjs, ${new Date().toISOString()})`, '');
  lines.push(`- wasm after wasm-opt -Oz: ${size.wasmRaw} bytes (${mb(size.wasmRaw)}), gzip -9 ${size.wasmGzip} bytes (${mb(size.wasmGzip)}); JS glue ${size.jsRaw} bytes (${size.jsGzip} gzip). Target ≤ 2 MB gzip: ${size.wasmGzip + size.jsGzip <= 2e6 ? 'met' : 'NOT met'}.`);
  lines.push(`- served by ${server.kind}; headless Debian Chromium, SwiftShader (software), 2 shared cores.`, '');
  lines.push('| backend | method | solve median µs (per-frame timer) | solve mean µs (batch pass) | frames |', '|---|---|---|---|---|');
  for (const r of results) {
    for (const m of METHODS) {
      const s = r.solve[m];
      lines.push(`| ${r.backend} | ${m} | ${median(s.perFrame).toFixed(1)} | ${s.batchMeanUs.toFixed(1)} | ${s.perFrame.filter(Number.isFinite).length} |`);
    }
  }
  const fx = (v, d = 2) => (v === null || v === undefined || !Number.isFinite(v) ? '–' : v.toFixed(d));
  lines.push('', '| backend | avatars | worker | views in worker | app.frame() median ms | bridge main-thread median ms | rAF interval median ms | worker solve median µs (encode + views) | worker µs per avatar | round trip median ms | lag median frames |', '|---|---|---|---|---|---|---|---|---|---|---|');
  for (const r of results) {
    for (const key of ['1', '8', '1w', '8w']) {
      const f = r.frames[key];
      const w = f.worker;
      const on = key.endsWith('w');
      lines.push(`| ${r.backend} | ${parseInt(key)} | ${on ? 'on' : 'off'} | ${w.avatars} | ${fx(median(f.inFrame))} | ${on ? fx(w.mainMs, 3) : '–'} | ${fx(median(f.intervals))} | ${on ? fx(w.solveMicros, 0) : '–'} | ${on ? fx(w.perAvatarMicros, 0) : '–'} | ${on ? fx(w.roundTripMs) : '–'} | ${on ? fx(w.latencyFrames, 1) : '–'} |`);
    }
  }
  lines.push('', '| backend | first frame, fresh profile (calibrates) ms | calibration ms | first frame, second visit (cached) ms |', '|---|---|---|---|');
  for (const r of results) {
    lines.push(`| ${r.backend} | ${r.fresh.first.toFixed(0)} | ${r.fresh.calibrationMs.toFixed(0)} (${r.fresh.calibration}) | ${r.cached.first.toFixed(0)} (${r.cached.calibration}) |`);
  }
  lines.push('', `crossOriginIsolated (timer resolution 5 µs when true, 100 µs when false): ${results.map((r) => `${r.backend} ${r.isolated}`).join(', ')}.`);
  const errs = results.flatMap((r) => r.consoleErrors.map((e) => `${r.backend}: ${e}`));
  lines.push(`Console errors during the measurement: ${errs.length ? errs.join('; ') : 'none'}.`);
  const md = lines.join('\n') + '\n';
  console.log(md);
  mkdirSync(join(REPO, 'target'), { recursive: true });
  writeFileSync(join(REPO, 'target/web-measure.md'), md);
  writeFileSync(join(REPO, 'target/web-measure.json'), JSON.stringify({ size, results }, null, 1));
}

main().catch((e) => { console.error(e); process.exit(1); });
