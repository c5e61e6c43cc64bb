// Browser tests of the page on both backends: WebGL2 (SwiftShader through
// ANGLE) and WebGPU (SwiftShader Vulkan). One browser launch per backend.
// Run: npm run build:web && node --test tests/browser/
import { test, describe, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { existsSync } from 'node:fs';
import { join } from 'node:path';
import { chromium } from 'playwright-core';
import { BACKENDS, CHROMIUM, SHARED_DATA, startServer, skipReason, requirePkg, keepScreenshot, canvasStats, canvasPixels, patchDiff } from './harness.mjs';

const skip = skipReason();
if (skip) console.log(`skipped: browser tests: ${skip}`);

let server;
before(async () => {
  if (skip) return;
  requirePkg();
  server = await startServer();
  console.log(`# serving www/ with ${server.kind} at ${server.url}`);
});
after(() => server?.close());

const status = (page) => page.evaluate(() => window.selftouch.status());
// Waits (bounded, generous: the machine may be loaded) until the page has
// solved more than `n` frames; resolves to the new count. No fixed sleeps:
// a blocked main thread (a calibration, a slow software-GPU frame) only delays it.
const solvedBeyond = async (page, n, timeout = 60_000) => {
  await page.waitForFunction((n) => window.selftouch.status().solvedFrames > n, n, { timeout, polling: 50 });
  return (await status(page)).solvedFrames;
};

for (const [backend, args] of Object.entries(BACKENDS)) {
  describe(`page on ${backend}`, { skip: skip ?? false, timeout: 600_000 }, () => {
    let browser, page;
    const consoleErrors = [];
    const guard = (name, fn) => async (t) => {
      try { await fn(t); } catch (e) { if (page) await keepScreenshot(page, `${backend}-${name}`); throw e; }
    };
    const open = async () => {
      await page.goto(server.url);
      await page.waitForFunction(() => window.selftouch && (window.selftouch.firstFrameMs !== null || window.selftouch.error), null, { timeout: 120_000 });
    };

    before(async () => {
      browser = await chromium.launch({ executablePath: CHROMIUM, args, headless: true });
      page = await browser.newPage({ viewport: { width: 1200, height: 760 } });
      page.on('console', (m) => { if (m.type() === 'error') consoleErrors.push(m.text()); });
      page.on('pageerror', (e) => consoleErrors.push(`page error: ${e.message}`));
      await open();
    });
    after(async () => { await browser?.close(); });

    test('loads the ogre and hand_on_belly without console errors and reports its backend', guard('load', async () => {
      const error = await page.evaluate(() => window.selftouch.error);
      assert.equal(error, null, `the page failed to start: ${error}`);
      const s = await status(page);
      assert.equal(s.backend, backend);
      assert.equal(s.avatar.name, 'ogre');
      assert.match(s.take.name, /^hand_on_belly/);
      assert.equal(s.method, 'egocentric');
      assert.equal(s.calibration, 'calibrated', 'a fresh profile fits the body surface');
      assert.equal(s.avatar.body, 'calibrated');
      assert.ok(Array.isArray(s.contacts));
      assert.deepEqual(s.errors, []);
      assert.deepEqual(consoleErrors, []);
      const t = await page.evaluate(() => ({ first: window.selftouch.firstFrameMs, ...window.selftouch.timings }));
      console.log(`# ${backend}: first rendered frame ${t.first.toFixed(0)} ms after navigation start (calibration ${t.calibrationMs.toFixed(0)} ms)`);
    }));

    test('plays the default take and the canvas is not blank', guard('render', async () => {
      const f0 = (await status(page)).solvedFrames;
      // Several frames solved while playing (the condition, not a sleep).
      await solvedBeyond(page, f0 + 3);
      const st = await canvasStats(page);
      console.log(`# ${backend}: canvas ${st.width}x${st.height}, ${(st.foreground * 100).toFixed(1)} % non-background, luma std ${st.lumaStd.toFixed(1)}`);
      // Three bodies cover well over 1 % of the view; a white or cleared-only canvas has no foreground at all.
      assert.ok(st.foreground > 0.01 && st.lumaStd > 3, `canvas looks blank: ${JSON.stringify(st)}`);
    }));

    test('egocentric and direct differ where the hand touches the belly', guard('contact', async () => {
      await page.evaluate(() => { document.getElementById('play').click(); }); // pause
      // Mid-take the performer's right palm rests on the belly (hand_on_belly).
      const best = await page.evaluate(() => ({ frame: Math.floor(window.selftouch.app.status().frameCount / 2) }));
      assert.ok(best.frame >= 0, 'the take has a contact frame');
      const probe = async (method) => {
        const p = await page.evaluate(({ f, method }) => {
          const app = window.selftouch.app;
          app.set_method(method); app.set_overlays(false); app.seek(f); app.frame();
          return { probe: app.contact_probe(), status: app.status() };
        }, { f: best.frame, method });
        await page.waitForTimeout(100);
        const img = await canvasPixels(page);
        const palms = p.probe.filter((c) => /right_palm/.test(c.target));
        const diffs = palms.map((c) => patchDiff(img, c.selected, c.direct, 20));
        return { ...p, mean: diffs.reduce((a, b) => a + b, 0) / diffs.length };
      };
      let ego, control;
      try {
        ego = await probe('egocentric');
        // Control: the same comparison with the direct method on both sides
        // (differences from perspective alone).
        control = await probe('direct');
      } finally {
        await page.evaluate(() => { const app = window.selftouch.app; app.set_method('egocentric'); app.set_overlays(true); document.getElementById('play').click(); });
      }
      const c = ego.status.contacts.find((x) => /right_palm/.test(x.target)) ?? ego.status.contacts[0];
      console.log(`# ${backend}: frame ${best.frame}, ${ego.probe.length} contacts, ${c.target}: egocentric ${(c.distance_m * 100).toFixed(1)} cm, direct ${(c.direct_distance_m * 100).toFixed(1)} cm; patch difference ${ego.mean.toFixed(1)} (control ${control.mean.toFixed(1)})`);
      assert.ok(ego.mean > 6 && ego.mean > 2 * control.mean, `views do not differ at the contact: ${ego.mean} vs control ${control.mean}`);
    }));

    test('the body-element overlays draw over the avatar views when switched on', guard('elements', async () => {
      await page.evaluate(() => { document.getElementById('play').click(); }); // pause
      const shot = async (on) => {
        await page.evaluate((on) => { const app = window.selftouch.app; app.set_element_overlays(on); app.seek(0); app.frame(); }, on);
        return canvasPixels(page);
      };
      let off, on;
      try {
        off = await shot(false);
        on = await shot(true);
      } finally {
        await page.evaluate(() => { window.selftouch.app.set_element_overlays(false); document.getElementById('play').click(); });
      }
      // Pixels that change by more than 24 (sum over RGB) with the overlays on:
      // the translucent capsules, triangles and head spheres of two bodies cover
      // well over 1 % of the canvas; the same frame drawn twice changes none.
      let changed = 0;
      for (let k = 0; k < off.data.length; k += 4) {
        const d = Math.abs(off.data[k] - on.data[k]) + Math.abs(off.data[k + 1] - on.data[k + 1]) + Math.abs(off.data[k + 2] - on.data[k + 2]);
        if (d > 24) changed++;
      }
      const fraction = changed / (off.data.length / 4);
      console.log(`# ${backend}: body elements change ${(fraction * 100).toFixed(1)} % of the canvas`);
      assert.ok(fraction > 0.01, `element overlays not visible: ${fraction}`);
      const s = await status(page);
      assert.deepEqual(s.errors, []);
    }));

    test('keyboard: space pauses, arrows step one frame', guard('keyboard', async () => {
      await page.locator('#canvas').focus();
      await page.keyboard.press('Space');
      const a = (await status(page)).frame;
      await page.keyboard.press('ArrowRight');
      const b = await status(page);
      assert.equal(b.frame, (a + 1) % b.frameCount);
      await page.keyboard.press('ArrowLeft');
      assert.equal((await status(page)).frame, a);
      await page.keyboard.press('Space'); // play again
    }));

    test('a malformed upload shows the reader error and the page keeps going', guard('malformed', async () => {
      await page.setInputFiles('#file', { name: 'broken.glb', mimeType: 'model/gltf-binary', buffer: Buffer.from('glTF\x02\x00\x00\x00 this is not a GLB') });
      await page.waitForFunction(() => document.getElementById('message').classList.contains('error'), null, { timeout: 10_000 });
      assert.match(await page.textContent('#message'), /broken\.glb/);
      await page.setInputFiles('#file', { name: 'notes.txt', mimeType: 'text/plain', buffer: Buffer.from('hello') });
      await page.waitForFunction(() => /unsupported file type/.test(document.getElementById('message').textContent), null, { timeout: 10_000 });
      const s0 = await status(page);
      assert.equal(s0.avatar.name, 'ogre', 'the previous avatar stays');
      await solvedBeyond(page, s0.solvedFrames); // status still advances
      const s1 = await status(page);
      assert.deepEqual(s1.errors, []);
      assert.deepEqual(consoleErrors, []);
    }));

    test('uploading a real avatar from the shared data works', guard('upload', async (t) => {
      const file = join(SHARED_DATA, 'avatars', 'godot-vrm_Godette_vrm_v4.vrm');
      if (!existsSync(file)) { console.log(`skipped: no shared data at ${file}`); t.skip(`no ${file}`); return; }
      await page.evaluate(() => { document.getElementById('message').className = ''; });
      await page.setInputFiles('#file', file);
      // The name changes as soon as the file is parsed, but the page then
      // calibrates (a synchronous fit of several hundred ms that blocks the
      // main thread, frames included): wait until the body is fitted.
      await page.waitForFunction(() => {
        const s = window.selftouch.status();
        return (s.avatar.name !== 'ogre' && (s.avatar.body === 'calibrated' || s.avatar.body === 'cached')) || document.getElementById('message').classList.contains('error');
      }, null, { timeout: 180_000, polling: 100 });
      const msg = await page.textContent('#message');
      const s = await status(page);
      assert.notEqual(s.avatar.name, 'ogre', `upload failed: ${msg}`);
      assert.ok(s.avatar.mappedBones >= 15, `humanoid mapped: ${s.avatar.mappedBones}`);
      assert.ok(!s.avatar.warnings.some((w) => /image/.test(w)), `textures decode: ${s.avatar.warnings}`);
      // Frames go on being solved with the new avatar.
      await solvedBeyond(page, s.solvedFrames);
      const st = await canvasStats(page);
      assert.ok(st.foreground > 0.01, `canvas blank after the upload: ${JSON.stringify(st)}`);
      assert.deepEqual(consoleErrors, []);
    }));

    test('a second visit takes the calibration from the cache', guard('cache', async () => {
      await open();
      const s = await status(page);
      assert.equal(s.avatar.name, 'ogre');
      assert.equal(s.calibration, 'cached');
      assert.equal(s.avatar.body, 'cached');
      assert.deepEqual(s.errors, []);
      assert.deepEqual(consoleErrors, []);
    }));
  });
}
