// The page's solve worker (a module Worker started by www/ui/solve-bridge.js):
// the page's own wasm module (pkg/selftouch.js) instantiated a second time,
// hosting a CrowdWorker that solves the crowd views (every avatar after the
// first selected one) while the main thread solves and draws the direct and
// first selected views with their overlays and metrics. Why this split, and
// the plan / input / result formats: src/web/session/crowd.rs.
//
// Messages in (handled one at a time, in order):
//   {op: 'plan', json}   the App's crowd_plan() JSON; → {op, ok, generation, views}
//   {op: 'solve', input} the App's crowd_input() Float64Array (transferred);
//                        → {op, ok, generation, seq, skins, micros, encodeUs, workerMs}
//                          (skins: Float32Array view-major, a column-major 4×4
//                          per avatar joint; micros: per view; both transferred)
// Anything else, or a failing op, → {op, ok: false, error} (the worker keeps
// its plan and goes on).
import init, { CrowdWorker } from './pkg/selftouch.js';

/** @type {CrowdWorker | null} */
let crowd = null;
const ready = init().then(() => { crowd = new CrowdWorker(); });

/** @param {any} m */
function handle(m) {
  if (!crowd) throw new Error('the wasm module did not start');
  switch (m && m.op) {
    case 'plan':
      crowd.set_plan(m.json);
      return [{ op: 'plan', ok: true, generation: crowd.generation(), views: crowd.views() }, []];
    case 'solve': {
      if (!(m.input instanceof Float64Array)) throw new Error('solve: input must be a Float64Array (App.crowd_input())');
      const t0 = performance.now();
      const encodeUs = crowd.solve(m.input);
      const skins = crowd.skins();
      const micros = crowd.micros();
      const workerMs = performance.now() - t0;
      return [{ op: 'solve', ok: true, generation: m.input[0], seq: m.input[1], skins, micros, encodeUs, workerMs }, [skins.buffer, micros.buffer]];
    }
    default:
      throw new Error(`unknown message ${JSON.stringify(m && m.op !== undefined ? m.op : m)} (plan or solve)`);
  }
}

self.onmessage = async (e) => {
  const m = e.data;
  try {
    await ready;
    const [reply, transfer] = handle(m);
    self.postMessage(reply, transfer);
  } catch (err) {
    self.postMessage({ op: (m && m.op) ?? null, ok: false, error: err && err.message ? err.message : String(err) });
  }
};
