// selftouch-solver: the selftouch retargeting solver as a small wasm module,
// for a three.js or Babylon app (in the page or in a Web Worker). Types and
// documentation: index.d.ts. Built by `npm run build:embed`.
import initWasm, { Solver } from './selftouch_solver.js';

export { Solver };

let ready = null;

/** Loads and instantiates the wasm once (later calls return the same promise). */
export function init(wasm) {
  ready ??= initWasm(wasm === undefined ? undefined : { module_or_path: wasm });
  return ready;
}

/**
 * The host objects of the avatar's joints, in output order: `lookup(name,
 * node)` gets each joint's name and glTF node index and returns the host's
 * node (or undefined for a joint the host does not have).
 */
export function bindJoints(solver, lookup) {
  const names = solver.avatarJointNames();
  const nodes = solver.avatarJointNodes();
  return names.map((name, i) => lookup(name, nodes[i]));
}

/**
 * Writes `rotations` (x, y, z, w per joint) and `root` (x, y, z) into host
 * nodes with a three.js/Babylon-like `quaternion.set(x, y, z, w)` (three.js
 * `Object3D`) or `rotationQuaternion.set(...)` (Babylon `TransformNode`),
 * and the root joint's `position.set(x, y, z)`. Returns the count written.
 */
export function applyPose(targets, rotations, root) {
  let n = 0;
  for (let i = 0; i < targets.length; i++) {
    const t = targets[i];
    if (!t) continue;
    const q = t.rotationQuaternion ?? t.quaternion;
    q.set(rotations[4 * i], rotations[4 * i + 1], rotations[4 * i + 2], rotations[4 * i + 3]);
    n++;
  }
  if (root && targets[0]) targets[0].position.set(root[0], root[1], root[2]);
  return n;
}

/**
 * A Web Worker hosting many solvers (one per avatar) so that solving does
 * not eat the render frame. Requests are answered in order; inputs are
 * copied (structured clone), outputs are transferred (no copy).
 */
export class SolverWorker {
  constructor(worker) {
    this.worker = worker;
    this.nextId = 1;
    this.pending = new Map();
    this.mainThreadMs = 0;
    worker.onmessage = (e) => {
      const t0 = performance.now();
      const { id, ok, result, error } = e.data;
      const p = this.pending.get(id);
      if (p) {
        this.pending.delete(id);
        if (ok) p.resolve(result); else p.reject(new Error(error));
      }
      this.mainThreadMs += performance.now() - t0;
    };
    worker.onerror = (e) => {
      const err = new Error(`selftouch worker: ${e.message ?? 'failed'}`);
      for (const p of this.pending.values()) p.reject(err);
      this.pending.clear();
    };
  }

  /** Starts the worker and its wasm. */
  static async create({ workerUrl = new URL('./worker.js', import.meta.url), wasm } = {}) {
    const w = new SolverWorker(new Worker(workerUrl, { type: 'module' }));
    await w.request({ op: 'init', wasm: wasm === undefined ? undefined : String(wasm) });
    return w;
  }

  /** Posts one request; resolves to the worker's result. */
  request(message, transfer = []) {
    const t0 = performance.now();
    const id = this.nextId++;
    const done = new Promise((resolve, reject) => this.pending.set(id, { resolve, reject }));
    this.worker.postMessage({ ...message, id }, transfer);
    this.mainThreadMs += performance.now() - t0;
    return done;
  }

  /** Adds an avatar driven by a performer (see AvatarSpec). */
  addAvatar(spec) { return this.request({ op: 'add', spec }); }

  /** Removes an avatar. */
  removeAvatar(avatarId) { return this.request({ op: 'remove', avatarId }); }

  /** Method and switches of one avatar's solver. */
  configure(avatarId, { method, options } = {}) { return this.request({ op: 'configure', avatarId, method, options }); }

  /** Every solver forgets its temporal history (e.g. when a take loops). */
  reset() { return this.request({ op: 'reset' }); }

  /** Solves take frame `index` on every avatar. */
  solveTakeFrame(index) { return this.request({ op: 'solve', frame: { kind: 'take', index } }); }

  /** Solves one live frame (performer rotations x, y, z, w per joint, root x, y, z, time in s) on every avatar. */
  solveFrame(rotations, root, timeS) { return this.request({ op: 'solve', frame: { kind: 'arrays', rotations, root, timeS } }); }

  /** Solves one remote-view wire frame (performer frame bytes) on every avatar. */
  solveWireFrame(bytes) { return this.request({ op: 'solve', frame: { kind: 'wire', bytes } }); }

  /** Stops the worker. */
  terminate() { this.worker.terminate(); }
}
