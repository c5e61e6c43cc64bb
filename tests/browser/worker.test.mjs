// Browser test of the page's solve worker (www/solve-worker.js,
// www/ui/solve-bridge.js, src/web/session/crowd.rs): with 8 avatars the
// crowd (views 2..8) is solved in a Web Worker; its poses must equal the
// main thread's solve of the same frame, the canvas must show the 8 avatars
// exactly as a main-thread solve draws them, a bad message to the worker
// must show as an error without stopping the view, and `?worker=0` must
// keep everything on the main thread. WebGL2 only: the worker does not
// depend on the graphics backend. Run: node --test tests/browser/worker.test.mjs
import { test, describe, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { chromium } from 'playwright-core';
import { BACKENDS, CHROMIUM, startServer, skipReason, requirePkg, keepScreenshot } from './harness.mjs';

const skip = skipReason();
if (skip) console.log(`skipped: worker test: ${skip}`);

const FRAME = 60; // hand_on_belly: the hand is on the belly
const CROWD = 8;

const T0 = Date.now();
const mark = (what) => console.log(`# ${((Date.now() - T0) / 1000).toFixed(1)} s: ${what}`);

describe('solve worker', { skip: skip ?? false, timeout: Number(process.env.WORKER_TEST_TIMEOUT_MS || 90_000) }, () => {
  let server, browser, page;
  const consoleErrors = [];
  const guard = (name, fn) => async (t) => {
    try { await fn(t); } catch (e) { if (page) await keepScreenshot(page, `worker-${name}`); throw e; }
  };
  const open = async (query) => {
    await page.goto(`${server.url}${query}`);
    await page.waitForFunction(() => window.selftouch && (window.selftouch.firstFrameMs !== null || window.selftouch.error), null, { timeout: 40_000 });
    const error = await page.evaluate(() => window.selftouch.error);
    assert.equal(error, null, `the page failed to start: ${error}`);
  };
  // Paused on FRAME with 8 avatars and no direct view; resolves once the
  // worker's result for a solve of FRAME made after the seek is applied.
  const settle = async () => {
    await page.evaluate(({ frame, crowd }) => {
      const st = window.selftouch;
      const play = document.getElementById('play');
      if (play.textContent === '⏸') play.click(); // pause
      document.getElementById('show-direct').checked = false;
      const c = document.getElementById('crowd');
      c.value = String(crowd);
      c.dispatchEvent(new Event('change'));
      st.app.seek(frame);
    }, { frame: FRAME, crowd: CROWD });
    const after = await page.evaluate(() => window.selftouch.app.solved_frames());
    await page.waitForFunction((n) => {
      const w = window.selftouch.worker.status();
      return w.appliedSeq !== null && w.appliedSeq > n + 1;
    }, after, { timeout: 20_000, polling: 20 });
  };

  before(async () => {
    if (skip) return;
    requirePkg();
    server = await startServer();
    browser = await chromium.launch({ executablePath: CHROMIUM, args: BACKENDS.webgl2, headless: true });
    page = await browser.newPage({ viewport: { width: 860, height: 540 } });
    page.on('console', (m) => { if (m.type() === 'error') consoleErrors.push(m.text()); });
    page.on('pageerror', (e) => consoleErrors.push(`page error: ${e.message}`));
    await open('');
    mark('page ready');
  });
  after(async () => { await browser?.close(); server?.close(); });

  test('the worker solves the crowd exactly like the main thread, and the canvas shows 8 avatars', guard('equal', async () => {
    await settle();
    mark('settled');
    const r = await page.evaluate(({ crowd }) => {
      const app = window.selftouch.app;
      const w = window.selftouch.worker;
      const frame = app.status().frame;
      // Between two animation frames: what the last frame drew.
      const fromWorker = [];
      for (let k = 2; k <= crowd; k++) fromWorker.push(Array.from(app.view_skin(k)));
      const selected = Array.from(app.view_skin(1)); // main thread, same frame
      // The same frame with the worker off: every view solved here.
      w.setEnabled(false);
      app.frame();
      const onMain = [];
      for (let k = 2; k <= crowd; k++) onMain.push(Array.from(app.view_skin(k)));
      w.setEnabled(true);
      let maxVsMain = 0, maxVsSelected = 0, moved = 0;
      for (let i = 0; i < fromWorker.length; i++) {
        for (let j = 0; j < selected.length; j++) {
          maxVsMain = Math.max(maxVsMain, Math.abs(fromWorker[i][j] - onMain[i][j]));
          maxVsSelected = Math.max(maxVsSelected, Math.abs(fromWorker[i][j] - selected[j]));
          moved = Math.max(moved, Math.abs(fromWorker[i][j] - (j % 5 === 0 ? 1 : 0)));
        }
      }
      return { frame, views: fromWorker.length, floats: selected.length, maxVsMain, maxVsSelected, moved, status: w.status() };
    }, { crowd: CROWD });
    console.log(`# frame ${r.frame}: ${r.views} worker views × ${r.floats} floats; max |worker − main-thread| ${r.maxVsMain}, vs the first selected view ${r.maxVsSelected}; largest entry off identity ${r.moved.toFixed(3)}`);
    console.log(`# worker status: ${JSON.stringify(r.status)}`);
    assert.equal(r.frame, FRAME);
    assert.equal(r.views, CROWD - 1);
    assert.equal(r.status.avatars, CROWD - 1);
    assert.ok(r.floats > 16 * 20, `${r.floats} skin floats`);
    // Same code on the same input: bit-equal is expected; 1e-5 (on matrix
    // entries of about unit size and metres) is the brief's bound.
    assert.ok(r.maxVsMain <= 1e-5, `worker and main-thread skins differ by ${r.maxVsMain}`);
    assert.ok(r.maxVsSelected <= 1e-5, `crowd and first selected view differ by ${r.maxVsSelected}`);
    assert.ok(r.moved > 0.05, 'the crowd is not posed (identity skins)');
    assert.ok(r.status.solveMicros > 0 && r.status.latencyFrames >= 1, `pipelining shows in the status: ${JSON.stringify(r.status)}`);

    // Pixels: after the worker's result is drawn again, the canvas is the
    // main-thread one, and each of the 8 avatars covers its place.
    await settle();
    mark('settled again');
    // A page screenshot clipped to the canvas (no element-stability waits).
    const clip = await page.locator('#canvas').boundingBox();
    const shot = async () => (await page.screenshot({ clip, timeout: 20_000 })).toString('base64');
    const withWorker = await shot();
    mark('screenshot');
    const places = await page.evaluate((crowd) => Array.from({ length: crowd }, (_, i) => Array.from(window.selftouch.app.view_screen(i + 1))), CROWD);
    await page.evaluate(() => window.selftouch.worker.setEnabled(false));
    await page.waitForFunction((n) => window.selftouch.app.solved_frames() > n + 2, await page.evaluate(() => window.selftouch.app.solved_frames()), { timeout: 20_000 });
    const onMain = await shot();
    await page.evaluate(() => window.selftouch.worker.setEnabled(true));
    mark('screenshot, worker off');
    // Decoded and compared in the page; only the figures come back.
    const px = await page.evaluate(async ({ pngs, places }) => {
      const decode = async (b64) => {
        const img = new Image();
        img.src = `data:image/png;base64,${b64}`;
        await img.decode();
        const c = document.createElement('canvas');
        [c.width, c.height] = [img.width, img.height];
        const ctx = c.getContext('2d');
        ctx.drawImage(img, 0, 0);
        return ctx.getImageData(0, 0, c.width, c.height);
      };
      const [a, b] = [await decode(pngs[0]), await decode(pngs[1])];
      const at = (img, x, y) => { const i = 4 * (Math.round(y) * img.width + Math.round(x)); return [img.data[i], img.data[i + 1], img.data[i + 2]]; };
      const far = (p, q) => Math.abs(p[0] - q[0]) + Math.abs(p[1] - q[1]) + Math.abs(p[2] - q[2]) > 30;
      const bg = at(a, 2, 2);
      // Within ±3 px of each avatar's chest point, some pixel is not background.
      const covered = places.map(([x, y]) => {
        for (let dy = -3; dy <= 3; dy++) for (let dx = -3; dx <= 3; dx++) if (far(at(a, x + dx, y + dy), bg)) return true;
        return false;
      });
      let sum = 0, differing = 0;
      for (let i = 0; i < a.data.length; i += 4) {
        const d = Math.abs(a.data[i] - b.data[i]) + Math.abs(a.data[i + 1] - b.data[i + 1]) + Math.abs(a.data[i + 2] - b.data[i + 2]);
        sum += d;
        if (d > 30) differing++;
      }
      return { width: a.width, height: a.height, covered, mean: sum / (a.data.length / 4), differing, n: a.data.length / 4 };
    }, { pngs: [withWorker, onMain], places });
    console.log(`# canvas ${px.width}x${px.height}: avatars at x = ${places.map((p) => p[0].toFixed(0)).join(', ')} px, covered ${px.covered.filter(Boolean).length}/${CROWD}; worker vs main-thread canvas: mean |ΔRGB| ${px.mean.toFixed(3)}, ${px.differing} pixels differ by > 30`);
    const withWorkerWidth = px.width;
    assert.ok(places.every((p) => p[0] > 0 && p[0] < withWorkerWidth), `avatars off screen: ${JSON.stringify(places)}`);
    assert.deepEqual(px.covered, Array(CROWD).fill(true), 'an avatar is missing from the canvas');
    assert.ok(px.differing < px.n * 0.001, `the worker's crowd draws differently (${px.differing} pixels)`);
  }));

  test('a bad message to the worker shows as an error and the view goes on', guard('error', async () => {
    const before = await page.evaluate(() => ({ solved: window.selftouch.app.solved_frames(), results: window.selftouch.worker.status().results }));
    await page.evaluate(() => {
      window.selftouch.worker.post({ op: 'bogus' });
      window.selftouch.worker.post({ op: 'solve', input: [1, 2, 3] });
    });
    await page.waitForFunction(() => window.selftouch.status().errors.some((e) => e.includes('Float64Array')), null, { timeout: 10_000 });
    const s = await page.evaluate(() => window.selftouch.status());
    const message = await page.locator('#message').textContent();
    console.log(`# errors: ${JSON.stringify(s.errors)}; message line: ${message}`);
    assert.ok(s.errors.some((e) => e.startsWith('solve worker: unknown message "bogus"')), JSON.stringify(s.errors));
    assert.match(message, /solve worker/);
    // The main view and the crowd keep going.
    await page.waitForFunction((b) => window.selftouch.app.solved_frames() > b.solved + 5 && window.selftouch.worker.status().results > b.results + 3, before, { timeout: 15_000 });
    assert.equal((await page.evaluate(() => window.selftouch.worker.status())).enabled, true);
    assert.deepEqual(consoleErrors, []);
  }));

  test('?worker=0 solves the crowd on the main thread', guard('off', async () => {
    await open('?worker=0');
    await page.evaluate(() => { const c = document.getElementById('crowd'); c.value = '8'; c.dispatchEvent(new Event('change')); });
    const n = await page.evaluate(() => window.selftouch.app.solved_frames());
    await page.waitForFunction((n) => window.selftouch.app.solved_frames() > n + 3, n, { timeout: 15_000 });
    const r = await page.evaluate(() => ({ w: window.selftouch.status().worker, off: window.selftouch.app.offloaded_views(), skin: Array.from(window.selftouch.app.view_skin(8)), first: Array.from(window.selftouch.app.view_skin(1)) }));
    assert.equal(r.w.enabled, false);
    assert.equal(r.w.started, false);
    assert.equal(r.off, 0);
    assert.equal(r.w.avatars, 0);
    // Posed on this thread: the last crowd member is the first selected view's pose.
    assert.deepEqual(r.skin, r.first);
  }));
});
