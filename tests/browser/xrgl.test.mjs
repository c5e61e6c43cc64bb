// The in-headset render path (src/web/xr_render.rs) on the WebGL2 backend:
// the page renders into a real WebGL2 framebuffer object of its own canvas
// context (an RGBA8 texture, as an XR layer's framebuffer would be), and the
// test reads its pixels back. IWER's layers have no framebuffer of their own
// (null = the canvas), so this is what proves the headset path draws.
// Run: SELFTOUCH_WEB_PROFILE=profiling npm run build:web && node --test tests/browser/xrgl.test.mjs
import { test, describe, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { chromium } from 'playwright-core';
import { BACKENDS, CHROMIUM, startServer, skipReason, requirePkg, keepScreenshot } from './harness.mjs';

const skip = skipReason();
if (skip) console.log(`skipped: browser tests: ${skip}`);

let server;
before(async () => {
  if (skip) return;
  requirePkg();
  server = await startServer();
});
after(() => server?.close());

const open = async (browser, query) => {
  const page = await browser.newPage({ viewport: { width: 640, height: 480 } });
  const errors = [];
  page.on('pageerror', (e) => errors.push(e.message));
  await page.goto(`${server.url}${query}`);
  await page.waitForFunction(() => window.selftouch && (window.selftouch.firstFrameMs !== null || window.selftouch.error), null, { timeout: 45_000 });
  assert.equal(await page.evaluate(() => window.selftouch.error), null);
  return { page, errors };
};

// Installs `window.xrgl` in the page: a 256×256 RGBA8 texture-backed FBO on
// the app's WebGL2 context, matrices, renders and pixel statistics.
const installHelpers = (page) => page.evaluate(() => {
  const app = window.selftouch.app;
  const gl = app.webgl_context();
  const W = 256, H = 256;
  const tex = gl.createTexture();
  gl.bindTexture(gl.TEXTURE_2D, tex);
  gl.texStorage2D(gl.TEXTURE_2D, 1, gl.RGBA8, W, H);
  gl.bindTexture(gl.TEXTURE_2D, null);
  const fb = gl.createFramebuffer();
  gl.bindFramebuffer(gl.FRAMEBUFFER, fb);
  gl.framebufferTexture2D(gl.FRAMEBUFFER, gl.COLOR_ATTACHMENT0, gl.TEXTURE_2D, tex, 0);
  const complete = gl.checkFramebufferStatus(gl.FRAMEBUFFER) === gl.FRAMEBUFFER_COMPLETE;
  gl.bindFramebuffer(gl.FRAMEBUFFER, null);
  // GL-style perspective (depth −1..1), as XRView.projectionMatrix.
  const persp = (fovDeg, near = 0.05, far = 100) => {
    const f = 1 / Math.tan((fovDeg * Math.PI) / 360);
    return [f, 0, 0, 0, 0, f, 0, 0, 0, 0, (far + near) / (near - far), -1, 0, 0, (2 * far * near) / (near - far), 0];
  };
  // view_from_world of an eye at (x, y, z) looking down −Z (facing = −1) or +Z (facing = +1).
  const lookZ = (x, y, z, facing) => facing < 0
    ? [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, -x, -y, -z, 1]
    : [-1, 0, 0, 0, 0, 1, 0, 0, 0, 0, -1, 0, x, -y, z, 1];
  const read = () => {
    const px = new Uint8Array(W * H * 4);
    gl.bindFramebuffer(gl.READ_FRAMEBUFFER, fb);
    gl.readPixels(0, 0, W, H, gl.RGBA, gl.UNSIGNED_BYTE, px);
    gl.bindFramebuffer(gl.READ_FRAMEBUFFER, null);
    return px;
  };
  const clearFbo = () => {
    gl.bindFramebuffer(gl.FRAMEBUFFER, fb);
    gl.clearColor(0, 0, 0, 0);
    gl.clear(gl.COLOR_BUFFER_BIT);
    gl.bindFramebuffer(gl.FRAMEBUFFER, null);
  };
  const eye = (view, fov, vp = [0, 0, W, H], clear = true) =>
    app.render_xr_view(fb, W, H, vp[0], vp[1], vp[2], vp[3], new Float32Array(view), new Float32Array(persp(fov)), clear);
  // Share of pixels of GL rows [y0, y1) and columns [x0, x1) farther than 30 (RGB sum) from `bg`.
  const share = (px, bg, [x0, x1] = [0, W], [y0, y1] = [0, H]) => {
    let n = 0, far = 0;
    for (let y = y0; y < y1; y++) for (let x = x0; x < x1; x++) {
      const i = 4 * (y * W + x);
      n++;
      if (Math.abs(px[i] - bg[0]) + Math.abs(px[i + 1] - bg[1]) + Math.abs(px[i + 2] - bg[2]) > 30) far++;
    }
    return far / n;
  };
  // Mean |a − b| over RGB; `mirrorB` compares a with b flipped left–right.
  const diff = (a, b, mirrorB = false) => {
    let s = 0;
    for (let y = 0; y < H; y++) for (let x = 0; x < W; x++) {
      const i = 4 * (y * W + x), j = 4 * (y * W + (mirrorB ? W - 1 - x : x));
      for (let c = 0; c < 3; c++) s += Math.abs(a[i + c] - b[j + c]);
    }
    return s / (3 * W * H);
  };
  window.xrgl = { app, gl, W, H, fb, complete, lookZ, read, clearFbo, eye, share, diff };
  return { complete, sameContext: gl === document.getElementById('canvas').getContext('webgl2') };
});

describe('XR render path on webgl2', { skip: skip ?? false, timeout: 60_000 }, () => {
  let browser, page, errors;
  const guard = (name, fn) => async () => {
    try { await fn(); } catch (e) { if (page) await keepScreenshot(page, `xrgl-${name}`); throw e; }
  };
  before(async () => {
    browser = await chromium.launch({ executablePath: CHROMIUM, args: BACKENDS.webgl2, headless: true });
    ({ page, errors } = await open(browser, '?backend=webgl2'));
  });
  after(async () => { await browser?.close(); });

  test('draws the avatar into a WebGL2 framebuffer object, upright', guard('draws', async () => {
    const setup = await installHelpers(page);
    assert.ok(setup.complete, 'the texture-backed FBO is complete');
    assert.ok(setup.sameContext, 'webgl_context() is the canvas context');
    const r = await page.evaluate(() => {
      const { app, read, clearFbo, eye, lookZ, share, W, H } = window.xrgl;
      app.set_xr_mode('world');
      clearFbo();
      const cleared = read();
      const clearedMax = cleared.reduce((m, v) => Math.max(m, v), 0);
      // The avatar as solved (at the origin, facing +Z), seen from 3 m in front, eye 1 m up.
      app.set_floor(false);
      eye(lookZ(0, 1, 3, -1), 70);
      const px = read();
      const bg = [px[0], px[1], px[2]]; // a corner: background
      const opaque = px.every((v, i) => i % 4 !== 3 || v === 255);
      const avatar = share(px, bg);
      // Floor on: below the horizon (eye height, looking level: the image's
      // centre row) is floor, above it sky; GL rows count from the bottom.
      app.set_floor(true);
      eye(lookZ(0, 1, 3, -1), 70);
      const f = read();
      const bottomRows = share(f, bg, [0, 40], [0, 12]);
      const topRows = share(f, bg, [0, 40], [H - 12, H]);
      return { clearedMax, opaque, avatar, bottomRows, topRows, ms: app.xr_view_ms() };
    });
    console.log(`# XR eye into a 256² FBO: avatar covers ${(100 * r.avatar).toFixed(1)} %, floor rows ${(100 * r.bottomRows).toFixed(0)} % / sky rows ${(100 * r.topRows).toFixed(0)} % off-background; last call ${r.ms.toFixed(2)} ms`);
    assert.equal(r.clearedMax, 0, 'a cleared FBO reads back all zero');
    assert.ok(r.opaque, 'the render cleared the whole FBO (alpha 255 everywhere)');
    assert.ok(r.avatar > 0.04 && r.avatar < 0.7, `avatar pixel share ${r.avatar}`);
    assert.ok(r.bottomRows > 0.9, `the floor is at the bottom in GL rows (${r.bottomRows})`);
    assert.ok(r.topRows < 0.1, `the sky is at the top in GL rows (${r.topRows})`);
  }));

  test('per-eye viewports: each call draws its half, the second keeps the first', guard('viewports', async () => {
    const r = await page.evaluate(() => {
      const { app, read, eye, lookZ, share, W, H } = window.xrgl;
      app.set_xr_mode('world');
      app.set_floor(false);
      eye(lookZ(0, 1, 3, -1), 70, [0, 0, W / 2, H], true);
      const one = read();
      const bg = [one[4 * (W - 1)], one[4 * (W - 1) + 1], one[4 * (W - 1) + 2]];
      const leftOnly = [share(one, bg, [0, W / 2]), share(one, bg, [W / 2, W])];
      eye(lookZ(0.03, 1, 3, -1), 70, [W / 2, 0, W / 2, H], false);
      const two = read();
      const both = [share(two, bg, [0, W / 2]), share(two, bg, [W / 2, W])];
      // Cost of one eye with the GPU work included: 10 eyes, then a read-back.
      const t0 = performance.now();
      for (let i = 0; i < 10; i++) eye(lookZ(0, 1, 3, -1), 70, [(i % 2) * W / 2, 0, W / 2, H], i % 2 === 0);
      read();
      const perEye = (performance.now() - t0) / 10;
      app.set_floor(true);
      return { leftOnly, both, perEye, callMs: app.xr_view_ms() };
    });
    console.log(`# per eye (128×256 viewport, SwiftShader, GPU included): ${r.perEye.toFixed(2)} ms; main-thread call ${r.callMs.toFixed(2)} ms`);
    assert.ok(r.leftOnly[0] > 0.04, `left eye drawn (${r.leftOnly[0]})`);
    assert.equal(r.leftOnly[1], 0, 'nothing outside the first viewport');
    assert.ok(r.both[1] > 0.04, `right eye drawn (${r.both[1]})`);
    assert.ok(Math.abs(r.both[0] - r.leftOnly[0]) < 1e-9, 'the second eye kept the first');
  }));

  test('the mirror shows the avatar\'s front, 1.5 m ahead, mirrored', guard('mirror', async () => {
    const r = await page.evaluate(() => {
      const { app, read, eye, lookZ, diff, share } = window.xrgl;
      app.set_floor(false);
      // The user stands where the avatar is solved (origin, facing +Z, as
      // the live path places them), eyes 1 m up.
      app.set_xr_mode('mirror');
      app.recentre_xr_mirror();
      app.set_xr_viewer(new Float32Array([-1, 0, 0, 0, 0, 1, 0, 0, 0, 0, -1, 0, 0, 1, 0, 1]));
      eye(lookZ(0, 1, 0, +1), 90);
      const mirror = read();
      // References, avatar as solved: seen from its front (the mirrored
      // eye: 1.5 m ahead, looking back) and from behind.
      app.set_xr_mode('world');
      eye(lookZ(0, 1, 1.5, -1), 90);
      const front = read();
      eye(lookZ(0, 1, -1.5, +1), 90);
      const back = read();
      app.set_xr_mode('mirror');
      app.set_floor(true);
      const bg = [mirror[0], mirror[1], mirror[2]];
      return {
        drawn: share(mirror, bg),
        vsFrontFlipped: diff(mirror, front, true),
        vsFront: diff(mirror, front, false),
        vsBackFlipped: diff(mirror, back, true),
      };
    });
    console.log(`# mirror image vs the front view flipped: ${r.vsFrontFlipped.toFixed(2)}, unflipped: ${r.vsFront.toFixed(2)}, vs the back view: ${r.vsBackFlipped.toFixed(2)} (mean |ΔRGB|, 0..255); avatar share ${(100 * r.drawn).toFixed(1)} %`);
    assert.ok(r.drawn > 0.05, `the mirrored avatar is in view (${r.drawn})`);
    // A mirror image is the front view flipped left–right (light reflected
    // too), so it matches that up to edge pixels, and matches the back view
    // (same silhouette, shaded side) clearly worse.
    assert.ok(r.vsFrontFlipped < 2, `mirror ≈ flipped front view (${r.vsFrontFlipped})`);
    assert.ok(r.vsFrontFlipped * 2 < r.vsBackFlipped, `front (${r.vsFrontFlipped}) beats back (${r.vsBackFlipped})`);
    assert.deepEqual(errors, []);
  }));
});

describe('XR render path on webgpu', { skip: skip ?? false, timeout: 60_000 }, () => {
  test('refuses with a clear error naming ?backend=webgl2', async () => {
    const browser = await chromium.launch({ executablePath: CHROMIUM, args: BACKENDS.webgpu, headless: true });
    try {
      const { page } = await open(browser, '');
      const r = await page.evaluate(() => {
        const app = window.selftouch.app;
        let message = null;
        try {
          app.render_xr_view(null, 64, 64, 0, 0, 64, 64, new Float32Array(16), new Float32Array(16), true);
        } catch (e) { message = e.message; }
        return { backend: app.backend(), context: app.webgl_context() ?? null, message };
      });
      if (r.backend !== 'webgpu') { console.log(`# skipped: this Chromium gave ${r.backend}, not webgpu`); return; }
      assert.equal(r.context, null);
      assert.match(r.message, /needs the WebGL2 backend; open with \?backend=webgl2/);
    } finally {
      await browser.close();
    }
  });
});
