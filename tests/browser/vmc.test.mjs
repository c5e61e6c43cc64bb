// Browser test of VMC into the page and back out (WebGL2; the renderer does
// not matter here): a real `selftouch serve --vmc-port 0 --vmc-send` on
// loopback, a Node UDP sender playing a VMC performer (OSC bundles written
// here, in the shape VirtualMotionCapture sends), and a Node UDP listener
// standing for the VTuber tool that receives the retargeted avatar.
//
// What is checked, with why the expected values are right:
// - the page follows the sent bones: the sender's left upper arm is
//   +90° about Unity Z (arm down from the T-pose), then −90° (arm up); in
//   selftouch's right-handed frame those are −90° and +90° about +Z
//   (src/vmc/bones.rs: (x, y, z, w) → (x, −y, −z, w)), every other bone at
//   rest. The left upper arm points along +X in the canonical T-pose, so
//   on the egocentric avatar (the solver may move the arm: only its
//   direction is checked) it points down (y < −0.9), then up (y > 0.7);
//   with the direct method (normalised rotations copied) the avatar's
//   canonical left upper arm is Rz(+90°) within 2·10⁻³ rad (the wire's
//   1.6·10⁻⁴ rad quantisation, float rounding through two rigs);
// - the listener receives valid VMC bundles (root, bones, time, OK) whose
//   LeftUpperArm rotation (direct method) is, back in Unity's frame, the
//   raised arm's (0, 0, −sin 45°, cos 45°) within the same 2·10⁻³ rad.
// Run: npm run build:web && cargo build --features server --bin selftouch &&
//      node --test tests/browser/vmc.test.mjs
import { test, describe, before, after } from 'node:test';
import assert from 'node:assert/strict';
import dgram from 'node:dgram';
import { chromium } from 'playwright-core';
import { BACKENDS, CHROMIUM, skipReason, requirePkg, keepScreenshot, startSelftouchServe, angleBetween } from './harness.mjs';

const skip = skipReason();
if (skip) console.log(`skipped: browser tests: ${skip}`);

const S45 = Math.SQRT1_2;
const TOLERANCE_RAD = 2e-3;

/** `q · (1, 0, 0)` for a unit quaternion q = (x, y, z, w). */
function rotateX(q) {
  const [x, y, z, w] = q;
  return [1 - 2 * (y * y + z * z), 2 * (x * y + w * z), 2 * (x * z - w * y)];
}


// --- a minimal OSC 1.0 writer and reader (big-endian, 4-byte padded) ---
function oscString(s) {
  const b = Buffer.from(`${s}\0`, 'utf8');
  return Buffer.concat([b, Buffer.alloc((4 - (b.length % 4)) % 4)]);
}
function oscMessage(address, args) {
  const tags = ',' + args.map((a) => (typeof a === 'string' ? 's' : Number.isInteger(a.i) ? 'i' : 'f')).join('');
  const parts = [oscString(address), oscString(tags)];
  for (const a of args) {
    if (typeof a === 'string') parts.push(oscString(a));
    else if (a.i !== undefined) { const b = Buffer.alloc(4); b.writeInt32BE(a.i); parts.push(b); } else { const b = Buffer.alloc(4); b.writeFloatBE(a); parts.push(b); }
  }
  return Buffer.concat(parts);
}
function oscBundle(messages) {
  const parts = [oscString('#bundle'), Buffer.from([0, 0, 0, 0, 0, 0, 0, 1])];
  for (const m of messages) { const n = Buffer.alloc(4); n.writeInt32BE(m.length); parts.push(n, m); }
  return Buffer.concat(parts);
}
/** Every message of a packet: `[{ address, args }]`; throws on malformed input. */
function oscRead(buf) {
  const out = [];
  const str = (o) => { const end = buf.indexOf(0, o); if (end < 0) throw new Error('unterminated string'); return [buf.toString('utf8', o, end), (end + 4) & ~3]; };
  const packet = (o, n) => {
    if (buf.toString('utf8', o, o + 7) === '#bundle') {
      let p = o + 16;
      while (p < o + n) { const len = buf.readInt32BE(p); packet(p + 4, len); p += 4 + len; }
      if (p !== o + n) throw new Error('bundle element sizes do not add up');
      return;
    }
    let [address, p] = str(o);
    let tags;
    [tags, p] = str(p);
    const args = [];
    for (const t of tags.slice(1)) {
      if (t === 's') { let s; [s, p] = str(p); args.push(s); } else if (t === 'f') { args.push(buf.readFloatBE(p)); p += 4; } else if (t === 'i') { args.push(buf.readInt32BE(p)); p += 4; } else throw new Error(`tag ${t}`);
    }
    out.push({ address, args });
  };
  packet(0, buf.length);
  return out;
}

/** One VMC frame: root, hips 0.95 m up, the left upper arm at `arm` (Unity quaternion), time, OK. */
function vmcFrame(arm, t) {
  return oscBundle([
    oscMessage('/VMC/Ext/Root/Pos', ['root', 0, 0, 0, 0, 0, 0, 1]),
    oscMessage('/VMC/Ext/Bone/Pos', ['Hips', 0, 0.95, 0, 0, 0, 0, 1]),
    oscMessage('/VMC/Ext/Bone/Pos', ['LeftUpperArm', 0, 0, 0, ...arm]),
    oscMessage('/VMC/Ext/T', [t]),
    oscMessage('/VMC/Ext/OK', [{ i: 1 }]),
  ]);
}

describe('VMC in and out on webgl2', { skip: skip ?? false, timeout: 120_000 }, () => {
  let server, browser, listener, sender;
  const received = [];
  before(async () => {
    requirePkg();
    listener = dgram.createSocket('udp4');
    listener.on('message', (m) => { if (received.length < 5000) received.push(m); });
    await new Promise((ok) => listener.bind(0, '127.0.0.1', ok));
    const out = `127.0.0.1:${listener.address().port}`;
    server = await startSelftouchServe(['--vmc-port', '0', '--vmc-bind', '127.0.0.1', '--vmc-send', out], /VMC out to udp:\/\//);
    sender = dgram.createSocket('udp4');
    browser = await chromium.launch({ executablePath: CHROMIUM, args: BACKENDS.webgl2, headless: true });
  });
  after(async () => { await browser?.close(); server?.close(); listener?.close(); sender?.close(); });

  test('the avatar follows the VMC performer and goes out as VMC', async () => {
    const t0 = Date.now();
    const udpPort = Number(server.lines.find((l) => l.includes('VMC in on')).match(/:(\d+) /)[1]);
    const page = await browser.newPage({ viewport: { width: 640, height: 420 } });
    const errors = [];
    page.on('pageerror', (e) => errors.push(e.message));
    // The sender: 60 Hz, the arm as `arm` says.
    let arm = [0, 0, S45, S45]; // Unity +90° about Z: arm down
    let t = 0;
    const timer = setInterval(() => { t += 1 / 60; sender.send(vmcFrame(arm, t), udpPort, '127.0.0.1'); }, 1000 / 60);
    try {
      await page.goto(`${server.url}?vmc&backend=webgl2`);
      await page.waitForFunction(() => window.selftouch && (window.selftouch.firstFrameMs !== null || window.selftouch.error), null, { timeout: 60_000 });
      assert.equal(await page.evaluate(() => window.selftouch.error), null);
      assert.equal(await page.locator('#vmc').isVisible(), true, 'the VMC button shows when the server has --vmc-port');
      const waitVmc = (pred, arg) => page.waitForFunction(({ pred, arg }) => {
        const v = window.selftouch.status()?.vmc;
        return v ? new Function('v', 'arg', `return (${pred})(v, arg)`)(v, arg) : false;
      }, { pred: pred.toString(), arg }, { timeout: 30_000, polling: 50 });
      await waitVmc((v) => v.connected && v.frames > 20 && v.playout === 'live');
      const s = await page.evaluate(() => window.selftouch.status());
      assert.equal(s.take.name, 'remote performer', 'the VMC performer drives the page');
      assert.deepEqual(s.vmc.tracking.hands, [true, false], 'the left arm was sent, the right was not');
      await page.waitForTimeout(400); // past the jitter buffer's delay
      const armOf = () => page.evaluate(() => window.selftouch.app.vmc_avatar_pose().world_rotations.leftUpperArm);
      const down = rotateX(await armOf());
      assert.ok(down[1] < -0.9, `arm down: the egocentric avatar's left upper arm points ${down}`);

      // Raise the arm.
      const n = (await page.evaluate(() => window.selftouch.status().vmc.frames));
      arm = [0, 0, -S45, S45];
      await waitVmc((v, n) => v.frames > n + 30, n);
      await page.waitForTimeout(400);
      const up = rotateX(await armOf());
      assert.ok(up[1] > 0.7, `arm up: the egocentric avatar's left upper arm points ${up}`);
      // The direct method copies the normalised rotations: exact.
      await page.evaluate(() => window.selftouch.app.set_method('direct'));
      await page.waitForTimeout(300);
      const upDirect = await armOf();
      const eUp = angleBetween(upDirect, [0, 0, S45, S45]);
      assert.ok(eUp < TOLERANCE_RAD, `arm up, direct: avatar left upper arm ${upDirect} is ${eUp} rad from Rz(+90°)`);

      // Out: the listener got VMC bundles of the raised arm. Posts made
      // after the switch to direct (counted by the page) are what it checks.
      const s0 = (await page.evaluate(() => window.selftouch.status().vmc.sent));
      await waitVmc((v, s0) => v.sent > s0 + 1, s0);
      const k0 = received.length;
      await waitVmc((v, s0) => v.sent > s0 + 4, s0);
      const until = Date.now() + 5000;
      while (received.length === k0 && Date.now() < until) await new Promise((r) => setTimeout(r, 50));
      const recent = received.slice(k0);
      assert.ok(recent.length > 0, 'VMC datagrams arrive');
      const msgs = recent.flatMap(oscRead);
      for (const a of ['/VMC/Ext/Root/Pos', '/VMC/Ext/Bone/Pos', '/VMC/Ext/T', '/VMC/Ext/OK']) assert.ok(msgs.some((m) => m.address === a), `has ${a}`);
      const lua = msgs.filter((m) => m.address === '/VMC/Ext/Bone/Pos' && m.args[0] === 'LeftUpperArm').at(-1);
      assert.ok(lua, 'LeftUpperArm is sent');
      assert.equal(lua.args.length, 8);
      const qOut = lua.args.slice(4, 8);
      const eOut = angleBetween(qOut, [0, 0, -S45, S45]);
      assert.ok(eOut < TOLERANCE_RAD, `sent LeftUpperArm ${qOut} is ${eOut} rad from the raised arm`);

      // A malformed datagram (an address without its NUL, a type tag
      // promising a float that is not there): counted and named, the
      // stream goes on.
      sender.send(Buffer.from('/VMC/Ext/Bone/Pos,f'), udpPort, '127.0.0.1');
      await waitVmc((v) => v.server && v.server.badPackets >= 1);
      const n2 = (await page.evaluate(() => window.selftouch.status().vmc.frames));
      await waitVmc((v, n) => v.frames > n + 10, n2);
      const v = (await page.evaluate(() => window.selftouch.status())).vmc;
      assert.match(v.server.lastError, /VMC datagram from 127\.0\.0\.1:\d+, OSC/);
      const latest = await page.evaluate(() => fetch('/vmc/latest').then((r) => r.json()));
      assert.equal(v.malformed, 0);
      assert.equal(latest.ws.dropped, 0);
      assert.deepEqual(errors, []);
      console.log(`# VMC in: server broadcast ${latest.ws.frames} frames, page received ${v.frames} (last sequence ${v.lastSequence}); latency UDP receipt → page median ${v.latencyMs?.toFixed(2)} ms; bad datagram: ${v.server.lastError}; egocentric avatar's arm direction down ${down.map((v) => v.toFixed(2))}, up ${up.map((v) => v.toFixed(2))}; direct: ${eUp.toExponential(2)} rad from Rz(+90°)`);
      const ft = (await page.evaluate(() => window.selftouch.frameTimes())).sort((a, b) => a - b);
      const rs = await page.evaluate(() => window.selftouch.app.remote_status());
      // The latency uses the page's timeOrigin + now() against the server's
      // wall clock: their offset here, for reading the figure.
      const skewMs = await page.evaluate(() => Date.now() - (performance.timeOrigin + performance.now()));
      console.log(`# page clock: Date.now() − (timeOrigin + now()) = ${skewMs.toFixed(1)} ms`);
      console.log(`# jitter buffer: delay ${rs.jitter.delayMs.toFixed(0)} ms, interval ${rs.jitter.intervalMs.toFixed(1)} ms, jitter ${rs.jitter.jitterMs.toFixed(1)} ms, late ${rs.jitter.late}, overflow ${rs.jitter.overflow}`);
      console.log(`# page frame time (app.frame, software WebGL2) median ${ft[ft.length >> 1]?.toFixed(1)} ms over ${ft.length} frames: the WebSocket messages wait for the main thread`);
      console.log(`# VMC out: page posted ${v.sent} poses (${v.sendErrors} errors); listener got ${received.length} datagrams; sent LeftUpperArm error ${eOut.toExponential(2)} rad; test ${((Date.now() - t0) / 1000).toFixed(1)} s`);
    } catch (e) {
      await keepScreenshot(page, 'vmc');
      throw e;
    } finally {
      clearInterval(timer);
      await page.close();
    }
  });
});
