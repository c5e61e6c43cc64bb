// The headset draw inside the emulated session (issue 9 items 1, 2, 7):
// `/?xr=emulate` (WebGL2, the XR layer on the app's own context), iwer's
// Quest 3. Inside the running session the pixels the session shows are read
// back in its own frame callback (readPixels of the layer's framebuffer —
// null under iwer, i.e. the page canvas iwer shows) and checked: two eye
// views with the avatar in each, shifted by the eyes' parallax, in the
// mirror and in first person (the head not drawn); the session's end gives
// the desktop view back; then a controller session: the avatar's wrist
// follows the emulated controller's grip. Prints the per-frame time of the
// session's callback (median) and the live solve time.
// Screenshots: target/browser-artifacts/xrsession-{mirror,first-person,desktop-after}.png.
// Run: SELFTOUCH_WEB_PROFILE=profiling npm run build:web && node --test tests/browser/xrsession.test.mjs
import { test, describe, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { mkdirSync } from 'node:fs';
import { join } from 'node:path';
import { chromium } from 'playwright-core';
import { ARTIFACTS, BACKENDS, CHROMIUM, startServer, skipReason, requirePkg, keepScreenshot, canvasStats } from './harness.mjs';

const skip = skipReason();
if (skip) console.log(`skipped: xr session tests: ${skip}`);

let server;
before(async () => {
  if (skip) return;
  requirePkg();
  server = await startServer();
});
after(() => server?.close());

const median = (v) => { const s = v.filter(Number.isFinite).sort((a, b) => a - b); return s[Math.floor(s.length / 2)]; };
const p90 = (v) => { const s = v.filter(Number.isFinite).sort((a, b) => a - b); return s[Math.floor(s.length * 0.9)]; };

describe('the headset draw in the emulated session', { skip: skip ?? false, timeout: 150_000 }, () => {
  let browser, page;
  const errors = [];
  const status = () => page.evaluate(() => window.selftouch.status());
  const frames = async (n, timeout = 30_000) => {
    const f0 = (await status()).xr.frames;
    await page.waitForFunction((f) => window.selftouch.status().xr.frames >= f, f0 + n, { timeout, polling: 30 });
  };
  const guard = (name, fn) => async () => {
    try { await fn(); } catch (e) { if (page) await keepScreenshot(page, `xrsession-${name}`); throw e; }
  };
  /**
   * Reads back, in the session's next frame callback (after its draw), the
   * framebuffer the session drew into and measures each eye's viewport:
   * share of avatar pixels (farther than 30 in RGB sum from the viewport's
   * most frequent colour, the background: the floor is off), share in the upper
   * half (above the eyes' level when looking level), the avatar's centroid column relative to the viewport, the mean
   * |left − right| difference; plus the expected parallax shift of a point
   * `depthM` ahead: P00 · ipd / z · (viewport width / 2) pixels.
   */
  const capture = (depthM) => page.evaluate((z) => new Promise((done, fail) => {
    const xr = window.selftouch.xr;
    const timer = setTimeout(() => { xr.onFrame = null; fail(new Error('no XR frame within 15 s')); }, 15_000);
    xr.onFrame = (frame) => {
      xr.onFrame = null;
      clearTimeout(timer);
      const { gl, layer, ref } = xr;
      const pose = frame.getViewerPose(ref);
      const W = layer.framebufferWidth, H = layer.framebufferHeight;
      const px = new Uint8Array(W * H * 4);
      gl.bindFramebuffer(gl.READ_FRAMEBUFFER, layer.framebuffer);
      gl.readPixels(0, 0, W, H, gl.RGBA, gl.UNSIGNED_BYTE, px);
      gl.bindFramebuffer(gl.READ_FRAMEBUFFER, null);
      const eyes = pose.views.map((view) => {
        const vp = layer.getViewport(view);
        const [x0, w, h] = [vp.x, vp.width, vp.height];
        // The background: the most frequent colour of a grid of samples (the floor is off).
        const count = new Map();
        for (let y = vp.y; y < vp.y + h; y += 7) for (let x = x0; x < x0 + w; x += 7) {
          const i = 4 * (y * W + x), key = (px[i] << 16) | (px[i + 1] << 8) | px[i + 2];
          count.set(key, (count.get(key) ?? 0) + 1);
        }
        const top = [...count.entries()].sort((a, b) => b[1] - a[1])[0][0];
        const bg = [top >> 16, (top >> 8) & 255, top & 255];
        let n = 0, upper = 0, sx = 0;
        for (let y = vp.y; y < vp.y + h; y++) for (let x = x0; x < x0 + w; x++) {
          const i = 4 * (y * W + x);
          if (Math.abs(px[i] - bg[0]) + Math.abs(px[i + 1] - bg[1]) + Math.abs(px[i + 2] - bg[2]) > 30) {
            n++; sx += x - x0;
            if (y - vp.y >= h / 2) upper++; // GL rows count from the bottom
          }
        }
        return { eye: view.eye, vp: [vp.x, vp.y, w, h], share: n / (w * h), upper: upper / (w * h), cx: n ? sx / n : NaN, p00: view.projectionMatrix[0], pos: view.transform.position };
      });
      let diff = 0;
      if (eyes.length === 2) {
        const [a, b] = eyes.map((e) => e.vp);
        for (let y = 0; y < a[3]; y++) for (let x = 0; x < a[2]; x++) {
          const i = 4 * ((a[1] + y) * W + a[0] + x), j = 4 * ((b[1] + y) * W + b[0] + x);
          for (let c = 0; c < 3; c++) diff += Math.abs(px[i + c] - px[j + c]);
        }
        diff /= 3 * a[2] * a[3];
      }
      const ipd = eyes.length === 2 ? Math.hypot(eyes[1].pos.x - eyes[0].pos.x, eyes[1].pos.y - eyes[0].pos.y, eyes[1].pos.z - eyes[0].pos.z) : 0;
      const expectedShift = eyes.length === 2 ? (eyes[0].p00 * ipd / z) * (eyes[0].vp[2] / 2) : 0;
      done({ W, H, framebufferNull: layer.framebuffer === null, sameContext: gl === window.selftouch.app.webgl_context(), eyes, diff, ipd, expectedShift });
    };
  }), depthM);
  const show = (r) => r.eyes.map((e) => `${e.eye}: avatar ${(100 * e.share).toFixed(1)} % (upper half ${(100 * e.upper).toFixed(1)} %), centroid x ${e.cx.toFixed(1)} px`).join('; ');

  before(async () => {
    browser = await chromium.launch({ executablePath: CHROMIUM, args: BACKENDS.webgl2, headless: true });
    page = await browser.newPage({ viewport: { width: 900, height: 560 } });
    page.on('console', (m) => { if (m.type() === 'error') errors.push(m.text()); });
    page.on('pageerror', (e) => errors.push(`page error: ${e.message}`));
    await page.goto(`${server.url}?xr=emulate`);
    await page.waitForFunction(() => window.selftouch && ((window.selftouch.firstFrameMs !== null && window.selftouch.xr) || window.selftouch.error), null, { timeout: 90_000 });
    assert.equal(await page.evaluate(() => window.selftouch.error), null);
  });
  after(async () => { await browser?.close(); });

  test('mirror and first person: two eye views with the avatar, parallax, no head in first person; end gives the desktop back', guard('draw', async () => {
    mkdirSync(ARTIFACTS, { recursive: true });
    const before = await page.evaluate(() => {
      const c = document.getElementById('canvas');
      return { backend: window.selftouch.app.backend(), parent: c.parentElement.id, width: c.width, height: c.height };
    });
    assert.equal(before.backend, 'webgl2', '?xr=emulate picks the WebGL2 backend');
    await page.evaluate(async () => {
      const xr = window.selftouch.xr;
      xr.moveHead([0, 1.6, 0], [0, 0, 0, 1]);
      await xr.enter();
      window.selftouch.app.set_floor(false); // uniform background: every off-background pixel is the avatar
    });
    await page.waitForFunction(() => window.selftouch.status().xr.active, null, { timeout: 30_000 });
    await frames(4);
    const inSession = await page.evaluate(() => {
      const c = document.getElementById('canvas');
      return { inIwer: !!c.parentElement?.dataset.webxr_runtime, layerViews: window.selftouch.xr.layerViews };
    });
    assert.ok(inSession.inIwer, 'iwer shows the page canvas (the layer context\'s) in its container');

    // Mirror: the avatar stands where the user is, reflected 2 × 0.75 m ahead.
    const mirror = await capture(1.5);
    await page.locator('#canvas').screenshot({ path: join(ARTIFACTS, 'xrsession-mirror.png') });
    console.log(`# mirror (${mirror.W}×${mirror.H}, layer framebuffer ${mirror.framebufferNull ? 'null = canvas' : 'object'}): ${show(mirror)}; |L−R| ${mirror.diff.toFixed(2)}; ipd ${(1000 * mirror.ipd).toFixed(1)} mm, parallax expected ${mirror.expectedShift.toFixed(1)} px`);
    assert.ok(mirror.sameContext, 'the layer is on the app\'s WebGL2 context');
    assert.equal(mirror.eyes.length, 2, 'two views');
    assert.ok(mirror.eyes[0].vp[0] !== mirror.eyes[1].vp[0], 'side-by-side viewports');
    for (const e of mirror.eyes) assert.ok(e.share > 0.01 && e.share < 0.6, `${e.eye} eye: avatar share ${e.share}`);
    assert.ok(mirror.diff > 0.05, `the two eyes differ (${mirror.diff})`);
    // An object ahead appears further right in the left eye than in the right eye.
    const shift = mirror.eyes[0].cx - mirror.eyes[1].cx;
    assert.ok(shift > 0.5 * mirror.expectedShift && shift < 1.6 * mirror.expectedShift, `parallax shift ${shift.toFixed(2)} px vs ${mirror.expectedShift.toFixed(2)} px expected`);
    console.log(`# parallax: left − right centroid ${shift.toFixed(2)} px (expected ${mirror.expectedShift.toFixed(2)} px for 1.5 m)`);

    // First person, looking 45° down at the own body, the hands low at the
    // sides: the body is seen below, nothing of the avatar above (its head is not drawn).
    await page.evaluate(() => {
      const xr = window.selftouch.xr;
      xr.setMode('first-person');
      xr.placeHand('left', [-0.3, 0.85, 0.0]);
      xr.placeHand('right', [0.3, 0.85, 0.0]);
      const a = -Math.PI / 8; // half of −45° about X
      xr.moveHead([0, 1.6, 0], [Math.sin(a), 0, 0, Math.cos(a)]);
    });
    await frames(3);
    const fp = await capture(0.6);
    await page.locator('#canvas').screenshot({ path: join(ARTIFACTS, 'xrsession-first-person.png') });
    console.log(`# first person (looking 45° down): ${show(fp)}; |L−R| ${fp.diff.toFixed(2)}`);
    for (const [k, e] of fp.eyes.entries()) {
      assert.ok(e.share > 0.01, `${e.eye} eye: the body is seen (${e.share})`);
      assert.ok(e.upper < mirror.eyes[k].upper, `${e.eye} eye: upper half ${e.upper} vs mirror ${mirror.eyes[k].upper}`);
    }
    assert.ok(fp.diff > 0.05, 'the eyes differ');

    // Frame cost of the session's callback (input + live solve + both eyes), and of its draw part.
    await page.evaluate(() => { const xr = window.selftouch.xr; xr.setMode('mirror'); xr.moveHead([0, 1.6, 0], [0, 0, 0, 1]); });
    await frames(12);
    const t = await page.evaluate(() => ({ frame: window.selftouch.xr.frameTimes(), draw: window.selftouch.xr.drawTimes(), solve: window.selftouch.xr.solveTimes() }));
    console.log(`# session frame callback: median ${median(t.frame).toFixed(2)} ms, p90 ${p90(t.frame).toFixed(2)} ms; draw part (both eyes) median ${median(t.draw).toFixed(2)} ms; live solve median ${(median(t.solve) / 1000).toFixed(2)} ms, p90 ${(p90(t.solve) / 1000).toFixed(2)} ms over ${t.frame.length} frames`);
    assert.ok(t.frame.length >= 12 && median(t.frame) > 0);

    // End: iwer gives the canvas back, the page draws the desktop view again.
    await page.evaluate(() => { window.selftouch.app.set_floor(true); return window.selftouch.xr.end(); });
    await page.waitForFunction(() => !window.selftouch.xr.active, null, { timeout: 15_000 });
    const f0 = await page.evaluate(() => window.selftouch.frameTimes().length);
    await page.waitForFunction((n) => window.selftouch.frameTimes().length > n + 2 || window.selftouch.frameTimes().length >= 240, f0, { timeout: 20_000 });
    const after = await page.evaluate(() => {
      const c = document.getElementById('canvas');
      return { parent: c.parentElement.id, width: c.width, height: c.height, iwerBox: !!document.querySelector('[data-webxr_runtime]')?.isConnected };
    });
    const desk = await canvasStats(page);
    await page.locator('#canvas').screenshot({ path: join(ARTIFACTS, 'xrsession-desktop-after.png') });
    console.log(`# after end: canvas in #${after.parent} ${after.width}×${after.height} (before #${before.parent} ${before.width}×${before.height}), desktop view foreground ${(100 * desk.foreground).toFixed(1)} %`);
    assert.equal(after.parent, before.parent, 'the canvas is back in the page');
    assert.equal(after.iwerBox, false, 'iwer\'s container is gone');
    assert.ok(Math.abs(after.width - before.width) <= 2 && Math.abs(after.height - before.height) <= 2, 'the canvas has its size back');
    assert.ok(desk.foreground > 0.05 && desk.lumaStd > 3, `the desktop view is drawn again (${JSON.stringify(desk)})`);
    assert.deepEqual((await status()).errors, []);
  }));

  test('controllers: the grip drives the avatar\'s wrist; status input "controller"', guard('controller', async () => {
    await page.evaluate(async () => {
      const xr = window.selftouch.xr;
      xr.setInputMode('controller');
      xr.moveHead([0, 1.6, 0], [0, 0, 0, 1]);
      xr.placeController('right', [0.2, 1.2, -0.35], [0, 0, 0, 1]);
      xr.placeController('left', [-0.2, 1.2, -0.35], [0, 0, 0, 1]);
      await xr.enter();
    });
    await page.waitForFunction(() => window.selftouch.status().xr.active, null, { timeout: 30_000 });
    await frames(4);
    const s0 = await status();
    const right0 = s0.xr.hands.right;
    assert.equal(right0.input, 'controller', JSON.stringify(right0).slice(0, 200));
    assert.equal(right0.tracked, true);
    assert.equal(s0.xr.hands.left.input, 'controller');
    const w0 = s0.xr.avatarPoints.rightWrist, p0 = s0.xr.performerPoints.rightWrist;
    // Move the right controller 15 cm right and 10 cm up.
    await page.evaluate(() => window.selftouch.xr.placeController('right', [0.35, 1.3, -0.35]));
    await frames(4);
    const s1 = await status();
    const w1 = s1.xr.avatarPoints.rightWrist, p1 = s1.xr.performerPoints.rightWrist;
    const dw = w1.map((v, i) => v - w0[i]), dp = p1.map((v, i) => v - p0[i]);
    const fmt = (v) => v.map((x) => (100 * x).toFixed(1)).join(', ');
    console.log(`# controller moved (+15, +10, 0) cm: performer wrist moved (${fmt(dp)}) cm, avatar (ogre, egocentric) wrist (${fmt(dw)}) cm`);
    // The performer's wrist follows the grip rigidly (the grip did not turn).
    assert.ok(Math.abs(dp[0] - 0.15) < 0.02 && Math.abs(dp[1] - 0.10) < 0.02 && Math.abs(dp[2]) < 0.02, `performer wrist moved ${dp}`);
    // The avatar's wrist moves the same way (its own proportions: same direction, similar size).
    assert.ok(dw[0] > 0.07 && dw[1] > 0.04, `avatar wrist moved ${dw}`);
    const cos = (dw[0] * 0.15 + dw[1] * 0.1) / (Math.hypot(...dw) * Math.hypot(0.15, 0.1));
    assert.ok(cos > 0.8, `direction cosine ${cos}`);
    // Trigger and squeeze close the held fingers (index by the trigger, the others by the squeeze).
    const f0 = s1.xr.avatarFingers[1];
    await page.evaluate(() => window.selftouch.xr.pressController('right', 1, 1));
    await frames(4);
    const f1 = (await status()).xr.avatarFingers[1];
    const deg = (a) => a.map((x) => ((x * 180) / Math.PI).toFixed(0)).join('/');
    console.log(`# avatar right digit bends (thumb/index/middle/ring/little, °): controller released ${deg(f0)}, trigger + squeeze pressed ${deg(f1)}`);
    for (let d = 1; d < 5; d++) assert.ok(f1[d] > f0[d] + 0.3, `digit ${d}: ${f1[d]} vs ${f0[d]} rad`);
    await page.evaluate(async () => { await window.selftouch.xr.end(); window.selftouch.xr.setInputMode('hand'); });
    await page.waitForFunction(() => !window.selftouch.xr.active, null, { timeout: 15_000 });
    assert.deepEqual((await status()).errors, []);
    assert.deepEqual(errors, []);
  }));
});
