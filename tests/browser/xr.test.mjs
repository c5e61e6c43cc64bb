// Browser test of the live path (issue 9): `/?xr=emulate` loads iwer (an
// emulated Meta Quest 3 with hands), enters an immersive-vr session, poses
// the emulated hands (fist, pinch, index to lips) and checks that the
// avatar's finger rotations and contacts follow; hides a hand and checks it
// fades to rest; runs the performer calibration by moving the emulated head
// and hands through its seven steps (one screenshot per step, kept in
// target/browser-artifacts/calibration-<step>.png); prints the median solve
// time per XR frame. WebGL2 only: iwer supports WebGL layers only.
// Run: npm run build:web && node --test tests/browser/xr.test.mjs
import { test, describe, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { mkdirSync } from 'node:fs';
import { join } from 'node:path';
import { chromium } from 'playwright-core';
import { ARTIFACTS, BACKENDS, CHROMIUM, startServer, skipReason, requirePkg, keepScreenshot } from './harness.mjs';

const skip = skipReason();
if (skip) console.log(`skipped: xr browser tests: ${skip}`);

let server;
before(async () => {
  if (skip) return;
  requirePkg();
  server = await startServer();
  console.log(`# serving www/ with ${server.kind} at ${server.url}`);
});
after(() => server?.close());

const deg = (r) => (r * 180) / Math.PI;
const rad = (d) => (d * Math.PI) / 180;
const RIGHT = 1, THUMB = 0, INDEX = 1;

describe('live path on webgl2 with the iwer emulator', { skip: skip ?? false, timeout: 240_000 }, () => {
  let browser, page;
  const consoleErrors = [];
  const status = () => page.evaluate(() => window.selftouch.status());
  const xrFrames = async () => (await status()).xr.frames;
  /** Waits (bounded) for `n` more XR frames to be solved. */
  const frames = async (n, timeout = 30_000) => {
    const f0 = await xrFrames();
    await page.waitForFunction((f) => window.selftouch.status().xr.frames >= f, f0 + n, { timeout, polling: 30 });
  };
  const guard = (name, fn) => async (t) => {
    try { await fn(t); } catch (e) { if (page) await keepScreenshot(page, `xr-${name}`); throw e; }
  };
  const pose = (side, name) => page.evaluate(([s, n]) => window.selftouch.xr.setPose(s, n), [side, name]);
  const fingers = async () => (await status()).xr.avatarFingers[RIGHT];

  before(async () => {
    browser = await chromium.launch({ executablePath: CHROMIUM, args: BACKENDS.webgl2, headless: true });
    // A moderate viewport: every XR frame also draws the page canvas in software (SwiftShader).
    page = await browser.newPage({ viewport: { width: 1000, height: 620 } });
    page.on('console', (m) => { if (m.type() === 'error') consoleErrors.push(m.text()); });
    page.on('pageerror', (e) => consoleErrors.push(`page error: ${e.message}`));
    await page.goto(`${server.url}?xr=emulate`);
    await page.waitForFunction(() => window.selftouch && ((window.selftouch.firstFrameMs !== null && window.selftouch.xr) || window.selftouch.error), null, { timeout: 120_000 });
  });
  after(async () => { await browser?.close(); });

  test('enters an emulated immersive-vr session; status.xr has both hands with 25 joints', guard('enter', async () => {
    assert.equal(await page.evaluate(() => window.selftouch.error), null);
    assert.equal(await page.evaluate(() => window.selftouch.xr.supported), true, 'iwer installs an immersive-vr runtime');
    assert.equal(await page.isVisible('#enter-xr'), true, 'the Enter XR button is shown');
    await page.click('#enter-xr');
    await page.waitForFunction(() => window.selftouch.status().xr.active, null, { timeout: 30_000 });
    await frames(5);
    const s = await status();
    assert.equal(s.xr.head, 'ok');
    for (const side of ['left', 'right']) {
      const h = s.xr.hands[side];
      assert.equal(h.tracked, true, `${side} tracked`);
      assert.equal(h.joints.length, 25);
      assert.ok(h.joints.every((p) => p.length === 3 && p.every(Number.isFinite)));
      // iwer puts the hands in front of the body, around 1 m high: not the zeros of an untracked hand.
      assert.ok(h.joints[0][1] > 0.5, `${side} wrist y ${h.joints[0][1]}`);
    }
    assert.equal(await page.evaluate(() => window.selftouch.xr.lastError), null);
    assert.deepEqual(s.errors, []);
  }));

  test('fist, pinch and index to lips: the avatar fingers and the lips contact follow', guard('poses', async () => {
    await pose('right', 'relaxed');
    await frames(4);
    const relaxed = await fingers();
    await pose('right', 'fist');
    await frames(4);
    const fist = await fingers();
    await pose('right', 'pinch');
    await frames(4);
    const pinch = await fingers();
    const show = (f) => f.map((a) => deg(a).toFixed(0)).join('/');
    console.log(`# avatar right digit bends (thumb/index/middle/ring/little, degrees): relaxed ${show(relaxed)}, fist ${show(fist)}, pinch ${show(pinch)}`);
    // The fist flexes each finger by 85° + 100° + 65° = 250° over its three
    // joints; the avatar's fingers follow by well over half of that more than relaxed.
    for (let d = 1; d < 5; d++) assert.ok(fist[d] - relaxed[d] > rad(120), `digit ${d}: fist ${deg(fist[d])}° vs relaxed ${deg(relaxed[d])}°`);
    // A pinch bends the index (towards the thumb) more than relaxed, far less than a fist.
    assert.ok(pinch[INDEX] > relaxed[INDEX] + rad(15) && pinch[INDEX] < fist[INDEX] - rad(40), `pinch index ${deg(pinch[INDEX])}°`);

    await pose('right', 'lips');
    // The emulated hand feels its way to the mouth (www/xr.js) within a few dozen frames.
    await page.waitForFunction(() => {
      const p = window.selftouch.status().xr.performerPoints;
      return Math.hypot(...p.mouth.map((m, i) => m - p.rightIndexTip[i])) < 0.012;
    }, null, { timeout: 30_000, polling: 50 });
    await frames(3);
    const s = await status();
    const lips = s.contacts.filter((c) => c.target === 'right_index_tip');
    const dist = (p, a, b) => Math.hypot(...p[a].map((m, i) => m - p[b][i]));
    const avatarTipMouth = dist(s.xr.avatarPoints, 'mouth', 'rightIndexTip');
    console.log(`# index to lips: performer tip–mouth ${(1000 * dist(s.xr.performerPoints, 'mouth', 'rightIndexTip')).toFixed(1)} mm, egocentric avatar (ogre) tip–mouth ${(1000 * avatarTipMouth).toFixed(1)} mm; contacts ${JSON.stringify(s.contacts)}`);
    assert.equal(lips.length, 1, `the right index tip is a performer contact: ${JSON.stringify(s.contacts)}`);
    // Its nearest element is the face: a face triangle or the head sphere behind it.
    assert.match(lips[0].element, /^(face_|head$)/, 'on the face');
    assert.ok(Math.abs(lips[0].distance_m) < 0.03, `egocentric avatar: ${lips[0].distance_m} m from the face`);
    assert.ok(avatarTipMouth < 0.04, `the avatar's index tip is ${avatarTipMouth} m from its mouth`);
    await keepScreenshot(page, 'xr-index-to-lips');
  }));

  test('a hidden hand fades to rest over time', guard('fade', async () => {
    await pose('right', 'fist');
    await page.evaluate(() => window.selftouch.xr.placeHand('right', [0.2, 1.1, -0.35], [0, 0, 0, 1]));
    await frames(6);
    const bent = (await fingers())[INDEX];
    // Record every XR frame (the session's own callback): the frame time,
    // the avatar's index angle and the hand's weight; the hand disappears
    // after 3 frames, then 1.2 s more are recorded.
    const trace = await page.evaluate(() => new Promise((done) => {
      const out = [];
      const xr = window.selftouch.xr;
      let lostAt = null;
      xr.onFrame = (frame, t) => {
        const s = window.selftouch.status();
        out.push({ t, a: s.xr.avatarFingers[1][1], w: s.xr.hands.right.weight, tracked: s.xr.hands.right.tracked });
        if (out.length === 3) { xr.device.hands.right.connected = false; lostAt = t; }
        if (lostAt !== null && t - lostAt > 1200) { xr.onFrame = null; done(out); }
      };
    }));
    await page.evaluate(() => { window.selftouch.xr.device.hands.right.connected = true; });
    const FADE_MS = 300; // crate::live::estimate::FADE_S
    const k0 = trace.findIndex((p) => !p.tracked); // the first frame without the hand
    assert.ok(k0 > 0, 'the hand is reported untracked once hidden');
    const lost = trace.slice(k0);
    const last = trace.at(-1);
    const range = bent - last.a;
    const mid = lost.filter((p) => p.a < bent - 0.1 * range && p.a > last.a + 0.1 * range);
    // Frames that fall inside the fade (time since the last frame with the hand < FADE_S) must show it part-way.
    const inside = lost.filter((p) => p.t - trace[k0 - 1].t < 0.8 * FADE_MS);
    console.log(`# fade: index ${deg(bent).toFixed(0)}° → ${deg(last.a).toFixed(0)}°; frames after the loss (ms since the last tracked frame, °, weight): ${lost.slice(0, 8).map((p) => `${(p.t - trace[k0 - 1].t).toFixed(0)}:${deg(p.a).toFixed(0)}:${p.w.toFixed(2)}`).join(' ')}; ${mid.length} part-way`);
    assert.ok(lost.every((p) => !p.tracked), 'stays untracked');
    assert.ok(last.a < 0.35 * bent, `faded to rest: ${deg(last.a)}° of ${deg(bent)}°`);
    assert.equal(last.w, 0, 'weight 0 after the fade');
    // Not snapped: every frame inside the fade shows the hand on its way (weight strictly between 0 and 1).
    for (const p of inside) assert.ok(p.w > 0 && p.w < 1 && p.a < bent + 0.02 && p.a > last.a, `frame ${p.t - trace[k0 - 1].t} ms into the fade: weight ${p.w}, ${deg(p.a)}°`);
    if (inside.length === 0) console.log('# fade: the page ran too slowly to catch a frame inside the 0.3 s fade (checked natively at 90 Hz in web::session::live::tests)');
    for (let i = k0; i < trace.length; i++) assert.ok(trace[i].a <= trace[i - 1].a + 0.02, `not monotone at ${i}`);
  }));

  test('the calibration flow: seven steps with one screenshot each', guard('calibration', async () => {
    mkdirSync(ARTIFACTS, { recursive: true });
    // Place the emulated body for each step (local-floor = iwer's global space; the viewer looks along −Z).
    await page.evaluate(() => {
      const xr = window.selftouch.xr;
      for (const s of ['left', 'right']) { xr.setPose(s, 'relaxed'); xr.device.hands[s].connected = true; }
      xr.moveHead([0, 1.6, 0], [0, 0, 0, 1]);
      window.selftouch.app.zoom(5); // closer, for the screenshots
    });
    const joints = async (side) => (await status()).xr.hands[side].joints;
    const PICK = { palm: (j) => j[10].map((v, i) => 0.5 * (v + j[11][i])), wrist: (j) => j[0], indexTip: (j) => j[9] };
    /**
     * Places hands in one move (so a step's hold starts once): per side
     * `{ at, q, pick }` puts the picked joint (palm centre, wrist or index
     * tip) of the hand turned by `q` at `at`. The joints move rigidly with
     * iwer's hand position, so their offset from it is read once.
     */
    const put = async (spec) => {
      await page.evaluate((sp) => { for (const [side, { q }] of Object.entries(sp)) window.selftouch.xr.device.hands[side].quaternion.set(...q); }, spec);
      await frames(2);
      const s = await status();
      const moves = {};
      for (const [side, { at, pick }] of Object.entries(spec)) {
        const p = PICK[pick ?? 'palm'](s.xr.hands[side].joints);
        moves[side] = at.map((v, i) => v - p[i]);
      }
      await page.evaluate((mv) => {
        for (const [side, d] of Object.entries(mv)) { const h = window.selftouch.xr.device.hands[side]; h.position.set(h.position.x + d[0], h.position.y + d[1], h.position.z + d[2]); }
      }, moves);
    };
    const ID = [0, 0, 0, 1];
    const steps = {
      stand_straight: () => put({ left: { at: [-0.25, 0.9, -0.15], q: ID }, right: { at: [0.25, 0.9, -0.15], q: ID } }),
      arms_out: () => put({ left: { at: [-0.8, 1.42, 0], q: ID, pick: 'wrist' }, right: { at: [0.8, 1.42, 0], q: ID, pick: 'wrist' } }),
      // The other hand hangs low, out of the next step's reach (hips need both palms between 0.38 and 0.68 of the stature).
      palm_on_chest: () => put({ left: { at: [-0.45, 0.55, 0.05], q: ID }, right: { at: [0, 1.3, -0.05], q: ID } }),
      palm_on_belly: () => put({ right: { at: [0, 1.0, -0.06], q: ID } }),
      hands_on_hips: () => put({ left: { at: [-0.18, 0.95, 0.06], q: ID }, right: { at: [0.18, 0.95, 0.06], q: ID } }),
      hand_on_forearm: async () => {
        // Left arm forward; the right palm 12 cm up the left forearm from the wrist, on top of it.
        await put({ left: { at: [-0.1, 1.2, -0.45], q: ID, pick: 'wrist' } });
        await frames(2);
        const l = await joints('left');
        const dir = l[11].map((v, i) => v - l[0][i]);
        const n = Math.hypot(...dir);
        await put({ right: { at: l[0].map((v, i) => v - (dir[i] / n) * 0.12 + (i === 1 ? 0.045 : 0)), q: ID } });
      },
      fingertip_to_fingertip: () => put({ left: { at: [-0.008, 1.2, -0.35], q: ID, pick: 'indexTip' }, right: { at: [0.008, 1.2, -0.35], q: ID, pick: 'indexTip' } }),
    };
    const seen = [];
    for (const [i, [id, place]] of Object.entries(steps).entries()) {
      await place();
      // Standing needs the head only: place first, then start.
      if (i === 0) await page.evaluate(() => window.selftouch.app.xr_calibration_start());
      const c0 = (await status()).xr.calibration;
      assert.equal(c0.step, id, `step ${i}: ${JSON.stringify(c0)}`);
      // Screenshot while the step holds (its bar filling), then wait for the flow to move on.
      // Checked on every animation frame (after the XR frame): the first held frame leaves most of the hold for the screenshot.
      // The live solve is paused for the screenshot (the page is slow here: the flow would move on while it is taken).
      await page.waitForFunction((k) => {
        const c = window.selftouch.status().xr.calibration;
        const hit = !c || c.index > k || (c.holding && c.progress > 0.05);
        if (hit) window.selftouch.xr.paused = true;
        return hit;
      }, i, { timeout: 20_000, polling: 'raf' }).catch(() => {});
      const c = (await status()).xr.calibration;
      const file = join(ARTIFACTS, `calibration-${id}.png`);
      await page.waitForTimeout(300); // let the panel repaint (the main loop keeps running)
      await page.screenshot({ path: file });
      await page.evaluate(() => { window.selftouch.xr.paused = false; });
      seen.push(`${id}: ${c.holding ? `holding ${(100 * c.progress).toFixed(0)} %` : `waiting (${c.need})`}`);
      await page.waitForFunction((k) => { const c = window.selftouch.status().xr.calibration; return !c || c.index > k || c.done; }, i, { timeout: 20_000, polling: 30 })
        .catch(async () => { throw new Error(`step ${id} did not finish: ${JSON.stringify((await status()).xr.calibration)}`); });
      console.log(`# calibration step ${i + 1} ${id}: screenshot ${file} (${seen.at(-1)})`);
    }
    // The panel accepts the finished flow, stores it and the live performer uses it.
    await page.waitForFunction(() => window.selftouch.status().xr.performerCalibrated && !window.selftouch.status().xr.calibration, null, { timeout: 10_000 });
    const s = await status();
    const result = await page.textContent('#xr-calibration .result');
    console.log(`# calibration result: ${result}; performer height ${s.xr.performerHeightM.toFixed(3)} m`);
    // The emulated eyes are at 1.6 m: the stature follows the preset's eye/stature ratio (1.72 m performer, eyes ≈ 1.60 m).
    assert.ok(Math.abs(s.xr.performerHeightM - 1.72) < 0.05, `height ${s.xr.performerHeightM}`);
    const stored = await page.evaluate(async () => (await import('./ui/calibration.js')).cachedCalibration('performer:live'));
    assert.ok(stored && JSON.parse(stored).version === 1, 'stored in IndexedDB');
    const doc = JSON.parse(await page.evaluate(() => window.selftouch.app.performer_calibration_document()));
    assert.ok(doc.version >= 1 && doc.subject !== undefined, 'exportable as the shared calibration document');
  }));

  test('solve time per XR frame (median, printed)', guard('timing', async () => {
    await page.evaluate(() => { for (const s of ['left', 'right']) window.selftouch.xr.setPose(s, 'relaxed'); });
    await frames(30);
    const t = await page.evaluate(() => window.selftouch.xr.solveTimes());
    const sorted = t.filter(Number.isFinite).sort((a, b) => a - b);
    const median = sorted[Math.floor(sorted.length / 2)];
    const p90 = sorted[Math.floor(sorted.length * 0.9)];
    const s = await status();
    console.log(`# solve time per emulated XR frame (estimate + encode + egocentric solve on ${s.avatar.name}, webgl2 page): median ${(median / 1000).toFixed(2)} ms, p90 ${(p90 / 1000).toFixed(2)} ms over ${sorted.length} frames`);
    assert.ok(sorted.length >= 30 && median > 0);
    assert.deepEqual(s.errors, []);
    assert.deepEqual(consoleErrors, []);
  }));
});
