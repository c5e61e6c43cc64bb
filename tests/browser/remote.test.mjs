// Browser test of the shared remote view (WebGL2 backend: the renderer does
// not matter here). One Chromium; the relay path uses two contexts (two
// "browsers": performer and viewer share nothing but the relay), the
// BroadcastChannel path two pages of one context.
// Run: npm run build:web && cargo build --features server --bin selftouch &&
//      node --test tests/browser/remote.test.mjs
import { test, describe, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { chromium } from 'playwright-core';
import { BACKENDS, CHROMIUM, startServer, skipReason, requirePkg, keepScreenshot, angleBetween } from './harness.mjs';

const skip = skipReason();
if (skip) console.log(`skipped: browser tests: ${skip}`);

/**
 * Largest angle between the viewer's and the performer's joint rotations,
 * radians. The wire's smallest-three code is within 1.6·10⁻⁴ rad of each
 * rotation (src/remote docs); the viewer slerps two decoded frames where the
 * performer slerps the two exact ones, which stays within the larger of the
 * two endpoint errors; f32 rounding adds ~10⁻⁶. So 3·10⁻⁴ rad.
 */
const TOLERANCE_RAD = 3e-4;


const remote = (page) => page.evaluate(() => window.selftouch.status()?.remote ?? null);
const waitRemote = (page, pred, arg, timeout = 60_000) =>
  page.waitForFunction(({ pred, arg }) => {
    const r = window.selftouch?.status?.()?.remote;
    return r ? new Function('r', 'arg', `return (${pred})(r, arg)`)(r, arg) : false;
  }, { pred: pred.toString(), arg }, { timeout, polling: 50 });

/** Compares `n` viewer poses with what the performer sent at the same stream time. */
async function comparePoses(viewer, performer, n) {
  let worst = 0, compared = 0;
  for (let k = 0; k < n; k++) {
    const v = await viewer.evaluate(() => window.selftouch.app.remote_pose());
    if (!v) continue;
    const sent = await performer.evaluate((t) => { const r = window.selftouch.app.remote_sent_pose(t); return r ? Array.from(r) : null; }, v.timeS);
    if (!sent) continue;
    assert.equal(sent.length, v.rotations.length, 'same joint count');
    for (let j = 0; j < sent.length; j += 4) worst = Math.max(worst, angleBetween(sent.slice(j, j + 4), v.rotations.slice(j, j + 4)));
    compared++;
    await viewer.waitForTimeout(50);
  }
  return { worst, compared };
}

describe('remote view on webgl2', { skip: skip ?? false, timeout: 240_000 }, () => {
  let server, browser, performerCtx, viewerCtx;
  const errors = [];
  before(async () => {
    requirePkg();
    server = await startServer();
    console.log(`# serving www/ with ${server.kind} at ${server.url}`);
    browser = await chromium.launch({ executablePath: CHROMIUM, args: BACKENDS.webgl2, headless: true });
    // Two contexts share nothing (storage, BroadcastChannel) but the relay.
    performerCtx = await browser.newContext();
    viewerCtx = await browser.newContext();
  });
  after(async () => { await browser?.close(); server?.close(); });

  const open = async (context, url, name) => {
    // A small canvas: software rendering of two pages is the test's cost.
    const page = await context.newPage({ viewport: { width: 640, height: 420 } });
    page.on('pageerror', (e) => errors.push(`${name}: ${e.message}`));
    await page.goto(url);
    await page.waitForFunction(() => window.selftouch && (window.selftouch.firstFrameMs !== null || window.selftouch.error), null, { timeout: 120_000 });
    assert.equal(await page.evaluate(() => window.selftouch.error), null);
    return page;
  };

  test('relay: the viewer plays the performer\'s take, sees it leave and come back', async (t) => {
    if (server.kind !== 'selftouch serve') { t.skip('needs target/debug/selftouch built with --features server'); return; }
    const t0 = Date.now();
    let performer, viewer;
    try {
      performer = await open(performerCtx, `${server.url}?share`, 'performer');
      await waitRemote(performer, (r) => r.state === 'live' && r.viewerUrl);
      const p = await remote(performer);
      assert.equal(p.role, 'performer');
      assert.equal(p.transport, 'relay');
      assert.match(p.viewerUrl, /\?view=[A-Za-z0-9_-]{22}$/);
      viewer = await open(viewerCtx, p.viewerUrl, 'viewer');
      await waitRemote(viewer, (r) => r.framesReceived > 12 && r.state === 'live');
      const v0 = await remote(viewer);
      assert.equal(v0.role, 'viewer');
      assert.equal(v0.room, p.room);
      const s = await viewer.evaluate(() => window.selftouch.status());
      assert.equal(s.take.name, 'remote performer');
      assert.equal(s.avatar.name, 'ogre', 'the viewer retargets onto its own avatar');
      const f0 = s.solvedFrames;
      const cmp = await comparePoses(viewer, performer, 8);
      assert.ok(cmp.compared >= 4, `compared ${cmp.compared} poses`);
      assert.ok(cmp.worst < TOLERANCE_RAD, `viewer and performer rotations differ by ${cmp.worst} rad`);
      const v1 = await remote(viewer);
      assert.ok(v1.framesReceived > v0.framesReceived, 'frames keep coming');
      assert.ok((await viewer.evaluate(() => window.selftouch.status().solvedFrames)) > f0, 'the viewer solves');
      assert.equal(v1.malformed, 0);
      const p1 = await remote(performer);
      console.log(`# relay: performer sent ${p1.framesSent} frames, viewer received ${v1.framesReceived}; latency median ${v1.latencyMs.toFixed(1)} ms (send → receive); jitter buffer delay ${v1.jitter.delayMs.toFixed(0)} ms (interval ${v1.jitter.intervalMs.toFixed(1)} ms, jitter ${v1.jitter.jitterMs.toFixed(1)} ms), late ${v1.jitter.late}, duplicate ${v1.jitter.duplicate}; worst rotation difference ${cmp.worst.toExponential(2)} rad over ${cmp.compared} poses`);

      // The performer leaves: the relay tells the viewer.
      const shareUrl = p1.shareUrl;
      await performer.close();
      performer = null;
      await waitRemote(viewer, (r) => r.state === 'left', null, 20_000);
      assert.equal(await viewer.evaluate(() => document.getElementById('remote-overlay').dataset.state), 'left');
      // … and comes back to the same room (the share address resumes it).
      const n = (await remote(viewer)).framesReceived;
      performer = await open(performerCtx, shareUrl, 'performer again');
      await waitRemote(viewer, (r, n) => r.state === 'live' && r.framesReceived > n + 5, n);
      assert.equal((await remote(performer)).room, p.room);
      const cmp2 = await comparePoses(viewer, performer, 5);
      assert.ok(cmp2.compared >= 2 && cmp2.worst < TOLERANCE_RAD, `after the return: ${JSON.stringify(cmp2)}`);
      assert.deepEqual(errors, []);
      console.log(`# relay test: ${((Date.now() - t0) / 1000).toFixed(1)} s`);
    } catch (e) {
      if (viewer) await keepScreenshot(viewer, 'remote-viewer');
      if (performer) await keepScreenshot(performer, 'remote-performer');
      throw e;
    } finally {
      await performer?.close();
      await viewer?.close();
    }
  });

  test('BroadcastChannel: two tabs of one browser without the relay', async () => {
    const t0 = Date.now();
    const ctx = viewerCtx; // two tabs of one browser (its calibration cache is warm by now)
    let performer, viewer;
    try {
      performer = await open(ctx, `${server.url}?share=local`, 'local performer');
      await waitRemote(performer, (r) => r.state === 'live' && r.viewerUrl);
      const p = await remote(performer);
      assert.equal(p.transport, 'local');
      assert.match(p.viewerUrl, /\?view=[A-Za-z0-9_-]+&local$/);
      viewer = await open(ctx, p.viewerUrl, 'local viewer');
      await waitRemote(viewer, (r) => r.framesReceived > 8 && r.state === 'live');
      const cmp = await comparePoses(viewer, performer, 5);
      assert.ok(cmp.compared >= 2 && cmp.worst < TOLERANCE_RAD, JSON.stringify(cmp));
      const v = await remote(viewer);
      console.log(`# local: viewer received ${v.framesReceived}, latency median ${v.latencyMs.toFixed(1)} ms, worst rotation difference ${cmp.worst.toExponential(2)} rad`);
      await performer.close();
      performer = null;
      await waitRemote(viewer, (r) => r.state === 'left', null, 20_000);
      assert.deepEqual(errors, []);
      console.log(`# local test: ${((Date.now() - t0) / 1000).toFixed(1)} s`);
    } catch (e) {
      if (viewer) await keepScreenshot(viewer, 'remote-local-viewer');
      throw e;
    } finally {
      await performer?.close();
      await viewer?.close();
    }
  });
});
