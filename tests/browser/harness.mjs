// Shared set-up for the browser tests: a static server for www/ on
// 127.0.0.1 (selftouch serve when built with --features server, else a tiny
// node server with the same MIME types), and headless Debian Chromium per
// backend through playwright-core. No network is used.
import { spawn } from 'node:child_process';
import { createServer } from 'node:http';
import { existsSync, mkdirSync, readFileSync, statSync } from 'node:fs';
import { join, extname, resolve, normalize } from 'node:path';
import { fileURLToPath } from 'node:url';

export const REPO = resolve(fileURLToPath(new URL('../..', import.meta.url)));
export const WWW = join(REPO, 'www');
/** Screenshots of failing tests (kept as CI artifacts). */
export const ARTIFACTS = process.env.SELFTOUCH_ARTIFACTS || join(REPO, 'target/browser-artifacts');
export const CHROMIUM = process.env.CHROMIUM || '/usr/bin/chromium';
export const SHARED_DATA = resolve(REPO, '../shared/data');

const QUIET = ['--disable-background-networking', '--disable-component-update', '--disable-sync', '--no-first-run', '--disable-quic', '--no-sandbox'];
/** Chromium flags per backend (see /work/shared/ENVIRONMENT.md). */
export const BACKENDS = {
  webgl2: [...QUIET, '--enable-unsafe-swiftshader'],
  webgpu: [...QUIET, '--enable-unsafe-webgpu', '--enable-features=Vulkan', '--use-vulkan=swiftshader', '--use-angle=swiftshader'],
};

const MIME = { '.html': 'text/html; charset=utf-8', '.js': 'text/javascript; charset=utf-8', '.mjs': 'text/javascript; charset=utf-8', '.wasm': 'application/wasm', '.css': 'text/css; charset=utf-8', '.json': 'application/json', '.ts': 'text/plain', '.glb': 'model/gltf-binary', '.bvh': 'text/plain' };

function nodeServer() {
  const server = createServer((req, res) => {
    const url = new URL(req.url, 'http://x');
    let path = normalize(join(WWW, decodeURIComponent(url.pathname)));
    if (!path.startsWith(WWW)) { res.writeHead(403).end(); return; }
    if (existsSync(path) && statSync(path).isDirectory()) path = join(path, 'index.html');
    if (!existsSync(path)) { res.writeHead(404).end('not found'); return; }
    res.writeHead(200, { 'content-type': MIME[extname(path)] || 'application/octet-stream', 'cache-control': 'no-cache', 'cross-origin-opener-policy': 'same-origin', 'cross-origin-embedder-policy': 'require-corp' });
    res.end(readFileSync(path));
  });
  return new Promise((ok) => server.listen(0, '127.0.0.1', () => ok({ url: `http://127.0.0.1:${server.address().port}/`, kind: 'node', close: () => server.close() })));
}

/** Starts a server for www/: `{ url, kind, close }`. */
export async function startServer() {
  const bin = process.env.SELFTOUCH_BIN || join(REPO, 'target/debug/selftouch');
  if (existsSync(bin)) {
    const child = spawn(bin, ['serve', '--port', '0', '--root', WWW], { stdio: ['ignore', 'pipe', 'pipe'] });
    const url = await new Promise((ok) => {
      let out = '';
      child.stdout.on('data', (d) => { out += d; const m = out.match(/http:\/\/127\.0\.0\.1:\d+\//); if (m) ok(m[0]); });
      child.on('exit', () => ok(null));
      setTimeout(() => ok(null), 5000);
    });
    if (url) return { url, kind: 'selftouch serve', close: () => child.kill() };
    child.kill();
  }
  return nodeServer();
}

/** Why the browser tests cannot run here, or null. */
export function skipReason() {
  if (!existsSync(CHROMIUM)) return `no Chromium at ${CHROMIUM} (apt-get install -y chromium)`;
  return null;
}

/** Throws a clear error when www/pkg has not been built. */
export function requirePkg() {
  if (!existsSync(join(WWW, 'pkg/selftouch_bg.wasm'))) throw new Error('www/pkg has not been built: run `npm run build:web` first');
}

/** Keeps a screenshot of a failing page under target/browser-artifacts/. */
export async function keepScreenshot(page, name) {
  try {
    mkdirSync(ARTIFACTS, { recursive: true });
    const path = join(ARTIFACTS, `${name}.png`);
    await page.screenshot({ path });
    console.log(`# screenshot kept: ${path}`);
  } catch (e) {
    console.log(`# could not keep a screenshot: ${e.message}`);
  }
}

/**
 * Pixel statistics of the canvas as it appears on screen (a screenshot,
 * decoded by the page itself): fraction of pixels far from the corner
 * (background) colour, and the luminance standard deviation.
 */
export async function canvasStats(page) {
  const { width, height, data: d } = await decode(page, await page.locator('#canvas').screenshot());
  const bg = [d[0], d[1], d[2]];
  let far = 0, sum = 0, sum2 = 0;
  const n = d.length / 4;
  for (let i = 0; i < d.length; i += 4) {
    if (Math.abs(d[i] - bg[0]) + Math.abs(d[i + 1] - bg[1]) + Math.abs(d[i + 2] - bg[2]) > 30) far++;
    const y = 0.2126 * d[i] + 0.7152 * d[i + 1] + 0.0722 * d[i + 2];
    sum += y; sum2 += y * y;
  }
  const mean = sum / n;
  return { width, height, background: bg, foreground: far / n, lumaStd: Math.sqrt(Math.max(0, sum2 / n - mean * mean)) };
}

/** Decodes a PNG screenshot in the page: `{ width, height, data }` (RGBA bytes as an array). */
async function decode(page, png) {
  return page.evaluate(async (b64) => {
    const img = new Image();
    img.src = `data:image/png;base64,${b64}`;
    await img.decode();
    const c = document.createElement('canvas');
    c.width = img.width; c.height = img.height;
    const ctx = c.getContext('2d');
    ctx.drawImage(img, 0, 0);
    return { width: c.width, height: c.height, data: Array.from(ctx.getImageData(0, 0, c.width, c.height).data) };
  }, png.toString('base64'));
}

/** The canvas as it appears on screen, decoded: `{ width, height, data }`. */
export async function canvasPixels(page) {
  return decode(page, await page.locator('#canvas').screenshot());
}

/**
 * Mean absolute RGB difference (0..255) between the square patches of
 * half-size `r` pixels centred on `a` and on `b` of image `img`.
 */
export function patchDiff(img, a, b, r) {
  let sum = 0, n = 0;
  for (let dy = -r; dy <= r; dy++) {
    for (let dx = -r; dx <= r; dx++) {
      const [xa, ya, xb, yb] = [Math.round(a[0] + dx), Math.round(a[1] + dy), Math.round(b[0] + dx), Math.round(b[1] + dy)];
      if ([xa, xb].some((x) => x < 0 || x >= img.width) || [ya, yb].some((y) => y < 0 || y >= img.height)) continue;
      const ia = 4 * (ya * img.width + xa), ib = 4 * (yb * img.width + xb);
      for (let c = 0; c < 3; c++) sum += Math.abs(img.data[ia + c] - img.data[ib + c]);
      n += 3;
    }
  }
  return n ? sum / n : NaN;
}

/**
 * Starts `target/debug/selftouch serve --port 0 --root www ...extraArgs`
 * (built with --features server) and waits for its address lines:
 * `{ url, lines, close }`, `lines` every stdout line so far (a test reads
 * e.g. the VMC UDP port from them). Rejects after 30 s or if it exits.
 */
export async function startSelftouchServe(extraArgs, waitFor = /VMC in on udp:\/\//) {
  const bin = process.env.SELFTOUCH_BIN || join(REPO, 'target/debug/selftouch');
  if (!existsSync(bin)) throw new Error(`${bin} missing: cargo build --features server --bin selftouch`);
  const child = spawn(bin, ['serve', '--port', '0', '--root', WWW, ...extraArgs], { stdio: ['ignore', 'pipe', 'inherit'] });
  const lines = [];
  const url = await new Promise((ok, fail) => {
    let out = '';
    let url = null;
    child.stdout.on('data', (d) => {
      out += d;
      const parts = out.split('\n');
      out = parts.pop();
      for (const l of parts) {
        lines.push(l);
        const m = l.match(/http:\/\/127\.0\.0\.1:\d+\//);
        if (m) url = m[0];
      }
      if (url && lines.some((l) => waitFor.test(l))) ok(url);
    });
    child.on('exit', (code) => fail(new Error(`selftouch serve exited (${code}): ${lines.join(' | ')}`)));
    setTimeout(() => fail(new Error(`selftouch serve: no address in 30 s: ${lines.join(' | ')}`)), 30_000);
  });
  return { url, lines, close: () => child.kill() };
}

/**
 * Angle between unit quaternions a and b ([x, y, z, w]; q and −q alike),
 * radians: `2·atan2(|vec(a⁻¹b)|, |w(a⁻¹b)|)`, well conditioned near 0 (an
 * `acos` of the dot product would turn f32 rounding of 10⁻⁷ into 10⁻³ rad).
 */
export function angleBetween(a, b) {
  const [ax, ay, az, aw] = a, [bx, by, bz, bw] = b;
  // conj(a)·b
  const w = aw * bw + ax * bx + ay * by + az * bz;
  const x = aw * bx - ax * bw - ay * bz + az * by;
  const y = aw * by + ax * bz - ay * bw - az * bx;
  const z = aw * bz - ax * by + ay * bx - az * bw;
  return 2 * Math.atan2(Math.hypot(x, y, z), Math.abs(w));
}
