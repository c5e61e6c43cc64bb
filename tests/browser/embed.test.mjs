// The npm package (selftouch-solver) in its three.js + three-vrm example page
// (www/embed/), on one backend (WebGL2: the solver does not render; three.js
// draws with WebGL2 only). Checks: the page loads the project's ogre (VRM 1.0)
// and a VRM of ../shared/data, the avatar's bones move over the take (read
// back from three.js), no console errors; the worker path returns exactly
// the in-thread rotations. Bounded: about 30 s here.
// Run: npm run build:embed && node --test tests/browser/embed.test.mjs
import { test, describe, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { existsSync, readFileSync } from 'node:fs';
import { join } from 'node:path';
import { chromium } from 'playwright-core';
import { BACKENDS, CHROMIUM, SHARED_DATA, WWW, startServer, skipReason, keepScreenshot } from './harness.mjs';

const skip = skipReason();
if (skip) console.log(`skipped: embed browser tests: ${skip}`);
const SHARED_VRM = join(SHARED_DATA, 'avatars/vrm-addon_debug_robot.vrm');

/** Angle between two unit quaternions, radians. */
const angle = (a, b) => 2 * Math.acos(Math.min(1, Math.abs(a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3])));

describe('three.js + three-vrm example of the npm package', { skip: skip ?? false, timeout: 90_000 }, () => {
  let server, browser;
  before(async () => {
    if (!existsSync(join(WWW, 'pkg/embed/selftouch-solver/selftouch_solver_bg.wasm'))) {
      throw new Error('www/pkg/embed has not been built: run `npm run build:embed` first');
    }
    server = await startServer();
    console.log(`# serving www/ with ${server.kind} at ${server.url}`);
    browser = await chromium.launch({ executablePath: CHROMIUM, args: BACKENDS.webgl2, headless: true });
  });
  after(async () => { await browser?.close(); server?.close(); });

  /** Opens the example with `query`; returns { page, errors } once `solved > frames`. */
  async function open(query, frames = 40) {
    const page = await browser.newPage({ viewport: { width: 640, height: 480 } });
    const errors = [];
    page.on('console', (m) => { if (m.type() === 'error') errors.push(m.text()); });
    page.on('pageerror', (e) => errors.push(`page error: ${e.message}`));
    await page.route('**/shared-data/avatar.vrm', (route) => route.fulfill({ body: readFileSync(SHARED_VRM), contentType: 'model/gltf-binary' }));
    await page.goto(`${server.url}embed/${query}`);
    await page.waitForFunction(() => window.embedExample?.status().ready || window.embedExample?.status().error, null, { timeout: 30_000 });
    const st = await page.evaluate(() => window.embedExample.status());
    assert.equal(st.error, null, `the example failed: ${st.error}`);
    return { page, errors };
  }

  /** Bone rotations (from three.js) at two moments `frames` solved frames apart. */
  async function twoMoments(page, frames) {
    const solved = async () => (await page.evaluate(() => window.embedExample.status())).solved;
    const n0 = await solved();
    const a = await page.evaluate(() => window.embedExample.boneRotations());
    await page.waitForFunction((n) => window.embedExample.status().solved >= n, n0 + frames, { timeout: 30_000, polling: 50 });
    const b = await page.evaluate(() => window.embedExample.boneRotations());
    return [a, b];
  }

  const guard = (name, fn) => async () => {
    const ctx = {};
    try { await fn(ctx); } catch (e) { if (ctx.page) await keepScreenshot(ctx.page, `embed-${name}`); throw e; } finally { await ctx.page?.close(); }
  };

  test('the ogre (VRM 1.0) moves with hand_on_belly, every joint bound, no console errors', guard('ogre', async (ctx) => {
    const { page, errors } = await open('');
    ctx.page = page;
    const st = await page.evaluate(() => window.embedExample.status());
    assert.equal(st.avatar, 'ogre');
    assert.match(st.take.name, /^hand_on_belly/);
    assert.equal(st.bound, st.joints, 'every solver joint has a three.js node (bound by glTF node index)');
    const [a, b] = await twoMoments(page, 60);
    // Over 60 frames (0.67 s) of hand_on_belly the right arm reaches for the
    // belly: the arm bones turn by several degrees; the count of joints that
    // turned by > 2° must include both arm segments.
    const moved = Object.keys(a).filter((k) => angle(a[k], b[k]) > 2 * Math.PI / 180);
    console.log(`# ${moved.length}/${Object.keys(a).length} bones turned > 2° over 60 frames: ${moved.slice(0, 8).join(', ')}…`);
    assert.ok(moved.length >= 4, `only ${moved.length} bones moved`);
    assert.ok(Object.values(b).every((q) => Math.abs(Math.hypot(...q) - 1) < 1e-3), 'three.js holds unit quaternions');
    assert.deepEqual(errors, []);
  }));

  test('the worker path gives exactly the in-thread rotations; the page also runs from the worker', guard('worker', async (ctx) => {
    const { page, errors } = await open('?worker=1');
    ctx.page = page;
    const st = await page.evaluate(() => window.embedExample.status());
    assert.equal(st.mode, 'worker');
    const [a, b] = await twoMoments(page, 30);
    assert.ok(Object.keys(a).some((k) => angle(a[k], b[k]) > 2 * Math.PI / 180), 'the worker-driven avatar moves');
    // Same wasm, same inputs, same order: bit-identical output is expected
    // (the solver is deterministic; only the clock differs, and it feeds the
    // status only). `moved` shows the frames compared were not all rest.
    const r = await page.evaluate(() => window.embedExample.compareWorker(20));
    console.log(`# worker vs in-thread over 20 frames: ${r.compared} floats, max |diff| ${r.maxDiff}, largest change from rest ${r.moved.toFixed(3)}`);
    assert.equal(r.maxDiff, 0);
    assert.ok(r.compared === 20 * 55 * 4, `${r.compared} floats compared`);
    assert.ok(r.moved > 0.05);
    assert.deepEqual(errors, []);
  }));

  test('a VRM from ../shared/data (vrm-addon debug robot) loads and moves', guard('shared-vrm', async (ctx) => {
    if (!existsSync(SHARED_VRM)) { console.log(`# skipped: ${SHARED_VRM} not found`); return; }
    const { page, errors } = await open(`?avatar=${encodeURIComponent('/shared-data/avatar.vrm')}`);
    ctx.page = page;
    const st = await page.evaluate(() => window.embedExample.status());
    console.log(`# ${st.avatar}: ${st.bound}/${st.joints} joints bound`);
    assert.equal(st.bound, st.joints);
    // hand_on_belly stands still for its first ~40 frames, then the right
    // arm reaches for the belly (frames 40-90): 100 solved frames from the
    // start span the reach whenever the test starts reading.
    const [a, b] = await twoMoments(page, 100);
    const moved = Object.keys(a).filter((k) => angle(a[k], b[k]) > 2 * Math.PI / 180);
    console.log(`# ${moved.length} bones turned > 2° over 100 frames: ${moved.slice(0, 8).join(', ')}`);
    assert.ok(moved.length >= 2, `only ${moved.length} bones moved`);
    assert.ok(moved.some((k) => /arm/i.test(k)), `no arm bone among ${moved.join(', ')}`);
    assert.deepEqual(errors, []);
  }));
});
