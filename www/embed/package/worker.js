// selftouch-solver worker: hosts many solvers (one per avatar), all driven
// by the same performer frames. Protocol (every request has an `id`; every
// reply is `{id, ok, result}` or `{id, ok: false, error}`):
//   {op: 'init', wasm?}                       → {}
//   {op: 'add', spec: AvatarSpec}             → AddedAvatar
//   {op: 'remove', avatarId}                  → {}
//   {op: 'configure', avatarId, method?, options?} → {}
//   {op: 'reset'}                             → {} (every solver forgets its history)
//   {op: 'solve', frame}                      → WorkerFrame (rotation arrays transferred)
// where frame is {kind: 'take', index} | {kind: 'arrays', rotations, root, timeS}
// | {kind: 'wire', bytes}. See index.d.ts for the shapes.
import { init, Solver } from './index.js';

const solvers = new Map(); // avatarId -> Solver
let nextAvatar = 1;

function load(solver, spec) {
  const performer = solver.loadPerformer(spec.performer.bytes, spec.performer.name, spec.performer.calibration ?? null);
  const avatar = solver.loadAvatar(spec.avatar.bytes, spec.avatar.name, spec.avatar.calibration ?? null);
  if (spec.take) solver.loadTake(spec.take.bytes, spec.take.name);
  if (spec.method) solver.setMethod(spec.method);
  if (spec.options) solver.setOptions(spec.options);
  return { performer, avatar };
}

function solveAll(frame) {
  const t0 = performance.now();
  const poses = [];
  const transfer = [];
  for (const [avatarId, s] of solvers) {
    const a = performance.now();
    if (frame.kind === 'take') s.solveTakeFrame(frame.index);
    else if (frame.kind === 'arrays') s.solveFrame(frame.rotations, frame.root, frame.timeS);
    else if (frame.kind === 'wire') s.solveWireFrame(frame.bytes);
    else throw new Error(`unknown frame kind '${frame.kind}' (take, arrays or wire)`);
    const ms = performance.now() - a;
    const rotations = s.avatarRotations();
    const root = s.avatarRoot();
    transfer.push(rotations.buffer, root.buffer);
    poses.push({ avatarId, rotations, root, ms, status: s.status() });
  }
  return [{ poses, workerMs: performance.now() - t0 }, transfer];
}

async function handle(m) {
  switch (m.op) {
    case 'init':
      await init(m.wasm);
      return [{}];
    case 'add': {
      const s = new Solver();
      try {
        const info = load(s, m.spec);
        const avatarId = nextAvatar++;
        solvers.set(avatarId, s);
        return [{ avatarId, ...info, take: s.takeInfo() ?? null, jointNames: s.avatarJointNames(), jointNodes: s.avatarJointNodes() }];
      } catch (e) {
        s.free();
        throw e;
      }
    }
    case 'remove': {
      solvers.get(m.avatarId)?.free();
      solvers.delete(m.avatarId);
      return [{}];
    }
    case 'configure': {
      const s = solvers.get(m.avatarId);
      if (!s) throw new Error(`no avatar ${m.avatarId}`);
      if (m.method) s.setMethod(m.method);
      if (m.options) s.setOptions(m.options);
      return [{}];
    }
    case 'reset':
      for (const s of solvers.values()) s.reset();
      return [{}];
    case 'solve':
      return solveAll(m.frame);
    default:
      throw new Error(`unknown op '${m.op}'`);
  }
}

// Requests are handled one at a time, in order (init is async).
let queue = Promise.resolve();
self.onmessage = (e) => {
  const m = e.data;
  queue = queue.then(async () => {
    try {
      const [result, transfer = []] = await handle(m);
      self.postMessage({ id: m.id, ok: true, result }, transfer);
    } catch (err) {
      self.postMessage({ id: m.id, ok: false, error: err?.message ?? String(err) });
    }
  });
};
