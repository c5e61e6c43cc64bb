// Cost per avatar of the npm package (selftouch-solver) in Chromium: for 1,
// 4 and 8 avatars (the project's five, cycled) driven by hand_on_belly,
// median ms per frame solved in the page's main thread vs in one Web Worker,
// the round trip, and the main-thread time the worker path still costs
// (posting + handling replies): what moving the solver off the render
// thread saves. Prints one JSON document. Not a test (never asserts times).
// Run: npm run build:embed && node tests/browser/measure-embed.mjs [frames]
import { chromium } from 'playwright-core';
import { BACKENDS, CHROMIUM, startServer, skipReason } from './harness.mjs';

const skip = skipReason();
if (skip) { console.log(JSON.stringify({ skipped: skip })); process.exit(0); }
const frames = Number(process.argv[2] || 120);
const server = await startServer();
const browser = await chromium.launch({ executablePath: CHROMIUM, args: BACKENDS.webgl2, headless: true });
try {
  const page = await browser.newPage({ viewport: { width: 320, height: 240 } });
  const errors = [];
  page.on('pageerror', (e) => errors.push(e.message));
  // ?idle: the example loads its avatar but does not animate, so the
  // measurement has the main thread to itself.
  await page.goto(`${server.url}embed/?idle=1`);
  await page.waitForFunction(() => window.embedExample?.status().ready || window.embedExample?.status().error, null, { timeout: 60_000 });
  const r = await page.evaluate((frames) => window.embedExample.measure({ counts: [1, 4, 8], frames }), frames);
  const round = (x) => (typeof x === 'number' ? Math.round(x * 1000) / 1000 : x);
  console.log(JSON.stringify({
    take: 'hand_on_belly.bvh', method: 'egocentric', frames, browser: await browser.version(), cores: (await page.evaluate(() => navigator.hardwareConcurrency)),
    slowestAvatarLoadMs: round(r.slowestAvatarLoadMs),
    results: r.results.map((x) => Object.fromEntries(Object.entries(x).map(([k, v]) => [k, round(v)]))),
    errors,
  }, null, 1));
} finally {
  await browser.close();
  server.close();
}
