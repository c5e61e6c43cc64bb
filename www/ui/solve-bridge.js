// The main thread's end of the solve worker (www/solve-worker.js): after each
// app.frame() it sends the crowd's plan (when it changed) and the performer
// frame just solved; when the worker answers, the crowd's skinning matrices
// go to the App, which draws them from the next frame on. One request is in
// flight at a time and the main thread never waits, so the crowd is at
// least one frame behind the direct and first selected views
// (`latencyFrames`). Design and formats: src/web/session/crowd.rs.
//
// `?worker=0` solves everything on the main thread (no worker is started).

const KEEP = 240; // samples kept for the medians

function median(xs) {
  const s = xs.filter(Number.isFinite).sort((a, b) => a - b);
  if (!s.length) return null;
  const m = s.length >> 1;
  return s.length % 2 ? s[m] : 0.5 * (s[m - 1] + s[m]);
}

function push(ring, v) {
  ring.push(v);
  if (ring.length > KEEP) ring.shift();
}

export class SolveBridge {
  /**
   * @param {any} app the wasm App
   * @param {{ enabled: boolean, onError: (text: string) => void }} options
   */
  constructor(app, { enabled, onError }) {
    this.app = app;
    this.enabled = enabled && typeof Worker !== 'undefined';
    this.onError = onError;
    this.worker = null;
    this.planGeneration = null;
    this.inFlight = false;
    this.appliedSeq = null;
    this.results = 0;
    this.errors = 0;
    this.lastError = null;
    this.solveMicros = []; // worker: encode + every view, per result
    this.perAvatarMicros = []; // worker: mean view solve + skinning, per result
    this.workerMs = []; // worker: wall time of the whole message
    this.roundTripMs = [];
    this.mainMs = []; // main thread: posting and applying, per frame
    this.latency = [];
    this.sentAt = 0;
    this.sentSeq = null;
    this.sentGeneration = null;
    app.set_worker(this.enabled);
  }

  /** Starts the worker (the page calls it after its first frame). */
  start() {
    if (!this.enabled || this.worker) return;
    try {
      this.worker = new Worker(new URL('../solve-worker.js', import.meta.url), { type: 'module' });
    } catch (e) {
      this.fail(`solve worker did not start: ${e && e.message ? e.message : e}; solving on the main thread`);
      return;
    }
    this.worker.onmessage = (e) => this.receive(e.data);
    this.worker.onerror = (e) => {
      e.preventDefault();
      this.fail(`solve worker failed: ${e.message || 'script error'}; solving on the main thread`);
    };
    this.worker.onmessageerror = () => this.report('solve worker: a message could not be read');
  }

  /**
   * Switches the worker on or off without reloading (tests, measurements):
   * off, the main thread solves the crowd in app.frame().
   */
  setEnabled(on) {
    this.enabled = on && typeof Worker !== 'undefined';
    this.app.set_worker(this.enabled);
    this.inFlight = false;
    this.appliedSeq = null;
    if (this.enabled) this.start();
  }

  /** Gives up on the worker: the main thread solves the crowd again. */
  fail(text) {
    this.report(text);
    this.enabled = false;
    this.worker?.terminate();
    this.worker = null;
    this.inFlight = false;
    this.app.set_worker(false);
  }

  report(text) {
    this.errors++;
    if (text !== this.lastError) this.onError(text); // once per distinct message in a row
    this.lastError = text;
  }

  /** Posts any message (tests and debugging: a bad one must come back as an error). */
  post(message) {
    this.worker?.postMessage(message);
  }

  /** After each app.frame(): records the lag drawn, then sends the next job if the worker is free. */
  afterFrame() {
    if (!this.worker) return;
    const t0 = performance.now();
    const app = this.app;
    if (app.offloaded_views() === 0) return;
    if (this.appliedSeq !== null) push(this.latency, app.solved_frames() - this.appliedSeq);
    if (this.inFlight) return;
    const g = app.crowd_generation();
    if (g !== this.planGeneration) {
      const plan = app.crowd_plan();
      if (!plan) return;
      this.worker.postMessage({ op: 'plan', json: plan });
      this.planGeneration = g;
      this.appliedSeq = null;
    }
    const input = app.crowd_input();
    // Nothing new solved (a viewer waiting for the stream): nothing to send.
    if (!input.length || (input[1] === this.sentSeq && input[0] === this.sentGeneration)) return;
    this.sentSeq = input[1];
    this.sentGeneration = input[0];
    this.inFlight = true;
    this.sentAt = performance.now();
    this.worker.postMessage({ op: 'solve', input }, [input.buffer]);
    push(this.mainMs, performance.now() - t0);
  }

  receive(m) {
    if (!m.ok) {
      if (m.op === 'solve') this.inFlight = false;
      if (m.op === 'plan') this.planGeneration = null;
      this.report(`solve worker: ${m.error}`);
      return;
    }
    if (m.op !== 'solve') return;
    const t0 = performance.now();
    this.inFlight = false;
    push(this.roundTripMs, t0 - this.sentAt);
    try {
      if (this.app.set_crowd_skins(m.generation, m.skins)) {
        this.appliedSeq = m.seq;
        this.results++;
        const views = m.micros.length;
        let sum = 0;
        for (const v of m.micros) sum += v;
        push(this.solveMicros, m.encodeUs + sum);
        push(this.perAvatarMicros, views ? sum / views : NaN);
        push(this.workerMs, m.workerMs);
        this.lastError = null;
      }
    } catch (e) {
      this.report(`solve worker result: ${e && e.message ? e.message : e}`);
    }
    if (this.mainMs.length) this.mainMs[this.mainMs.length - 1] += performance.now() - t0;
  }

  /** `status().worker`: medians over the last 240 results / frames. */
  status() {
    return {
      enabled: this.enabled,
      started: this.worker !== null,
      avatars: this.enabled ? this.app.offloaded_views() : 0,
      solveMicros: median(this.solveMicros),
      perAvatarMicros: median(this.perAvatarMicros),
      workerMs: median(this.workerMs),
      roundTripMs: median(this.roundTripMs),
      mainMs: median(this.mainMs),
      latencyFrames: median(this.latency),
      lastLatencyFrames: this.latency.length ? this.latency[this.latency.length - 1] : null,
      appliedSeq: this.appliedSeq,
      results: this.results,
      errors: this.errors,
    };
  }

  /** Forgets the timing samples (the measurement starts a fresh window). */
  clearSamples() {
    for (const r of [this.solveMicros, this.perAvatarMicros, this.workerMs, this.roundTripMs, this.mainMs, this.latency]) r.length = 0;
  }
}
