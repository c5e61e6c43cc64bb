// Browser test of the WebHID Trackers panel (WebGL2; the renderer does not
// matter). Headless Chromium has no HID device, so the test feeds the
// page's report handler (`selftouch.hid.handleReport(deviceInfo, reportId,
// DataView)`, what an `inputreport` listener calls) the recorded report
// fixture tests/fixtures/hid/ds4_usb.bin — the bytes tests/hid.rs reads:
// a DualShock 4 at rest, a report with buttons, then 250 reports 4 ms apart
// turning at 90 °/s about +Y. Expected, as in tests/hid.rs: the decoded
// orientation is Ry(90°) within 1e-4 rad. Assigned to the head, the
// retargeted avatar's head (canonical humanoid, world) turns to Ry(90°)
// (0.1 rad allowed for the solver; before, it was over 1 rad away).
// A short report is refused, counted and named; without navigator.hid the
// panel says WebHID is missing.
// Run: npm run build:web && node --test tests/browser/hid.test.mjs
import { test, describe, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { readFileSync } from 'node:fs';
import { join } from 'node:path';
import { chromium } from 'playwright-core';
import { BACKENDS, CHROMIUM, REPO, startServer, skipReason, requirePkg, keepScreenshot, angleBetween } from './harness.mjs';

const skip = skipReason();
if (skip) console.log(`skipped: browser tests: ${skip}`);

const RY90 = [0, Math.SQRT1_2, 0, Math.SQRT1_2];

describe('WebHID trackers on webgl2', { skip: skip ?? false, timeout: 120_000 }, () => {
  let server, browser;
  before(async () => {
    requirePkg();
    server = await startServer();
    browser = await chromium.launch({ executablePath: CHROMIUM, args: BACKENDS.webgl2, headless: true });
  });
  after(async () => { await browser?.close(); server?.close(); });

  const open = async (init) => {
    const page = await browser.newPage({ viewport: { width: 640, height: 420 } });
    if (init) await page.addInitScript(init);
    await page.goto(`${server.url}?backend=webgl2`);
    await page.waitForFunction(() => window.selftouch && (window.selftouch.firstFrameMs !== null || window.selftouch.error), null, { timeout: 60_000 });
    assert.equal(await page.evaluate(() => window.selftouch.error), null);
    return page;
  };

  test('the recorded DualShock 4 reports turn the assigned head', async () => {
    const fixture = [...readFileSync(join(REPO, 'tests/fixtures/hid/ds4_usb.bin'))];
    const page = await open();
    try {
      const filters = await page.evaluate(() => JSON.parse(window.selftouch.app.constructor.hid_filters()));
      assert.deepEqual(filters[0], { vendorId: 0x054c, productId: 0x05c4 }, 'filters from the Rust driver table');
      const headOf = () => page.evaluate(() => window.selftouch.app.vmc_avatar_pose().world_rotations.head);
      const before = await headOf();
      const r = await page.evaluate((bytes) => {
        const pad = { vendorId: 0x054c, productId: 0x09cc, productName: 'fixture DualShock 4' };
        const all = Uint8Array.from(bytes);
        let last = null;
        for (let i = 0; i < all.length; i += 64) {
          // The report id is byte 0 of a hidraw record; WebHID gives it apart.
          last = window.selftouch.hid.handleReport(pad, all[i], new DataView(all.buffer, i + 1, 63));
        }
        return last;
      }, fixture);
      const eDecode = angleBetween(r.orientation, RY90);
      assert.ok(eDecode < 1e-4, `decoded ${r.orientation}: ${eDecode} rad from Ry(90°)`);
      assert.equal(r.positionM, null, 'the DualShock 4 gives no position');
      assert.ok(Math.abs(r.timeS - 1.004) < 1e-9, `device time ${r.timeS}`);
      assert.ok(angleBetween(before, RY90) > 1, `the head starts away from Ry(90°): ${before}`);
      const key = await page.evaluate(() => window.selftouch.status().hid.devices[0].device);
      assert.equal(key, '054c:09cc#0');
      // Assign through the panel's select, as a user would.
      await page.locator('#trackers select').selectOption('head');
      await page.waitForFunction(() => window.selftouch.status().hid.appliedFrames > 3, null, { timeout: 10_000 });
      const after = await headOf();
      const eHead = angleBetween(after, RY90);
      assert.ok(eHead < 0.1, `assigned head ${after} is ${eHead} rad from Ry(90°)`);
      // A short report: refused, counted, named; the orientation is kept.
      const bad = await page.evaluate(() => window.selftouch.hid.handleReport({ vendorId: 0x054c, productId: 0x09cc }, 1, new DataView(new ArrayBuffer(10))));
      assert.equal(bad, null);
      const st = (await page.evaluate(() => window.selftouch.status())).hid;
      assert.equal(st.available, true);
      assert.equal(st.devices.length, 1);
      assert.equal(st.devices[0].bone, 'head');
      assert.equal(st.devices[0].reports, 252);
      assert.equal(st.errors, 1);
      assert.match(st.lastError, /HID device '054c:09cc#0'.*report 0x01/);
      assert.ok(angleBetween(st.devices[0].orientation, RY90) < 1e-4);
      await page.waitForTimeout(300);
      assert.match(await page.locator('#trackers .last-error').textContent(), /last error: .*HID device/);
      console.log(`# HID: 252 fixture reports → orientation ${r.orientation.map((v) => v.toFixed(5)).join(' ')} (${eDecode.toExponential(2)} rad from Ry(90°)); assigned head ${eHead.toFixed(4)} rad from it (was ${angleBetween(before, RY90).toFixed(3)}); bad report: ${st.lastError}`);
    } catch (e) {
      await keepScreenshot(page, 'hid');
      throw e;
    } finally {
      await page.close();
    }
  });

  test('without navigator.hid the panel says so', async () => {
    const page = await open(() => { delete Navigator.prototype.hid; });
    try {
      assert.match(await page.locator('#trackers .availability').textContent(), /no WebHID/);
      assert.equal(await page.locator('#trackers .connect').isDisabled(), true);
      assert.equal((await page.evaluate(() => window.selftouch.status())).hid.available, false);
    } finally {
      await page.close();
    }
  });
});
