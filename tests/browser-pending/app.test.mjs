// Browser tests of the page on both backends: WebGL2 (SwiftShader through
// ANGLE) and WebGPU (SwiftShader Vulkan). One browser launch per backend.
// Run: npm run build:web && node --test tests/browser/
import { test, describe, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { existsSync, readdirSync } from 'node:fs';
import { join } from 'node:path';
import { chromium } from 'playwright-core';
import { BACKENDS, CHROMIUM, SHARED_DATA, startServer, skipReason, requirePkg, keepScreenshot, canvasStats } from './harness.mjs';

const skip = skipReason();
if (skip) console.log(`# skipping browser tests: ${skip}`);

let server;
before(async () => {
  if (skip) return;
  requirePkg();
  server = await startServer();
  console.log(`# serving www/ with ${server.kind} at ${server.url}`);
});
after(() => server?.close());

for (const [backend, args] of Object.entries(BACKENDS)) {
  describe(`page on ${backend}`, { skip: skip ?? false, timeout: 60_000 }, () => {
    let browser, page;
    const consoleErrors = [];
    const guard = (name, fn) => async (t) => {
      try { await fn(t); } catch (e) { if (page) await keepScreenshot(page, `${backend}-${name}`); throw e; }
    };

    before(async () => {
      browser = await chromium.launch({ executablePath: CHROMIUM, args, headless: true });
      page = await browser.newPage({ viewport: { width: 1200, height: 760 } });
      page.on('console', (m) => { if (m.type() === 'error') consoleErrors.push(m.text()); });
      page.on('pageerror', (e) => consoleErrors.push(`page error: ${e.message}`));
      await page.goto(server.url);
      await page.waitForFunction(() => window.selftouch && (window.selftouch.firstFrameMs !== null || window.selftouch.error), null, { timeout: 30_000 });
    });
    after(async () => { await browser?.close(); });

    test('loads without console errors and reports its backend', guard('load', async () => {
      const error = await page.evaluate(() => window.selftouch.error);
      assert.equal(error, null, `the page failed to start: ${error}`);
      const s = await page.evaluate(() => window.selftouch.status());
      assert.equal(s.backend, backend);
      assert.equal(s.avatar.name, 'ogre');
      assert.equal(s.take.name, 'arm-raise');
      assert.equal(s.method, 'direct');
      assert.deepEqual(s.contacts, []);
      assert.deepEqual(s.errors, []);
      assert.deepEqual(consoleErrors, []);
      const firstFrameMs = await page.evaluate(() => window.selftouch.firstFrameMs);
      console.log(`# ${backend}: first rendered frame ${firstFrameMs.toFixed(0)} ms after navigation start`);
    }));

    test('plays the default take and the canvas is not blank', guard('render', async () => {
      const f0 = await page.evaluate(() => window.selftouch.status().solvedFrames);
      await page.waitForTimeout(1500);
      const s = await page.evaluate(() => window.selftouch.status());
      assert.ok(s.solvedFrames > f0, 'frames are solved while playing');
      const times = await page.evaluate(() => Array.from(window.selftouch.app.solve_times()).filter((t) => !Number.isNaN(t)));
      const mean = times.reduce((a, b) => a + b, 0) / times.length;
      console.log(`# ${backend}: solve (direct) mean ${mean.toFixed(1)} µs, max ${Math.max(...times).toFixed(1)} µs over ${times.length} frames`);
      const st = await canvasStats(page);
      console.log(`# ${backend}: canvas ${st.width}x${st.height}, ${(st.foreground * 100).toFixed(1)} % non-background, luma std ${st.lumaStd.toFixed(1)}`);
      // The avatar and the performer cover well over 1 % of the view; a white or
      // cleared-only canvas has no foreground at all.
      assert.ok(st.foreground > 0.01 && st.lumaStd > 3, `canvas looks blank: ${JSON.stringify(st)}`);
    }));

    test('keyboard: space pauses, arrows step one frame', guard('keyboard', async () => {
      await page.locator('#canvas').focus();
      await page.keyboard.press('Space');
      const a = await page.evaluate(() => window.selftouch.status().frame);
      await page.keyboard.press('ArrowRight');
      const b = await page.evaluate(() => window.selftouch.status());
      assert.equal(b.frame, (a + 1) % b.frameCount);
      await page.keyboard.press('ArrowLeft');
      assert.equal(await page.evaluate(() => window.selftouch.status().frame), a);
      await page.keyboard.press('Space'); // play again
    }));

    test('a malformed upload shows the reader error and the page keeps going', guard('malformed', async () => {
      await page.setInputFiles('#file', { name: 'broken.glb', mimeType: 'model/gltf-binary', buffer: Buffer.from('glTF\x02\x00\x00\x00 this is not a GLB') });
      await page.waitForFunction(() => document.getElementById('message').classList.contains('error'), null, { timeout: 10_000 });
      const msg = await page.textContent('#message');
      assert.match(msg, /broken\.glb/);
      const s0 = await page.evaluate(() => window.selftouch.status());
      assert.equal(s0.avatar.name, 'ogre', 'the previous avatar stays');
      await page.waitForTimeout(400);
      const s1 = await page.evaluate(() => window.selftouch.status());
      assert.ok(s1.solvedFrames > s0.solvedFrames, 'status still advances');
      assert.deepEqual(consoleErrors, []);
    }));

    test('uploading a real avatar from the shared data works', guard('upload', async (t) => {
      const dir = join(SHARED_DATA, 'avatars');
      const file = join(dir, 'vrm-addon_debug_robot.vrm');
      if (!existsSync(file)) { t.skip(`no shared data at ${dir}`); console.log(`# skip: ${dir} is absent`); return; }
      assert.ok(readdirSync(dir).length > 0);
      await page.evaluate(() => { document.getElementById('message').className = ''; });
      await page.setInputFiles('#file', file);
      await page.waitForFunction(() => window.selftouch.status().avatar.name !== 'ogre' || document.getElementById('message').classList.contains('error'), null, { timeout: 20_000 });
      const msg = await page.textContent('#message');
      const s = await page.evaluate(() => window.selftouch.status());
      assert.notEqual(s.avatar.name, 'ogre', `upload failed: ${msg}`);
      assert.ok(s.avatar.mappedBones >= 15, `humanoid mapped: ${s.avatar.mappedBones}`);
      const f = s.solvedFrames;
      await page.waitForTimeout(300);
      assert.ok((await page.evaluate(() => window.selftouch.status().solvedFrames)) > f);
    }));
  });
}
