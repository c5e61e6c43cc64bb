// Type check of the npm package's hand-written index.d.ts (`npx tsc -p
// www/embed/tsconfig.json`, after `npm run build:embed`): an integrator's use
// of the API, and a guard that every method index.d.ts declares on `Solver`
// exists on the class wasm-bindgen generated (catches a renamed Rust method).
import { init, Solver, SolverWorker, bindJoints, applyPose, type SolveStatus, type CharacterInfo } from '../pkg/embed/selftouch-solver/index.js';
import type { Solver as Generated } from '../pkg/embed/selftouch-solver/selftouch_solver.js';

type Declared = Omit<Solver, 'free'>;
const generatedHasEveryDeclaredMethod = (g: Generated): { [K in keyof Declared]: unknown } => g;

export async function demo(take: Uint8Array, vrm: Uint8Array): Promise<number[]> {
  await init();
  const s = new Solver();
  const info: CharacterInfo = s.loadAvatar(vrm, 'a.vrm');
  s.loadPerformer(take, 't.bvh');
  s.setMethod('egocentric');
  s.setOptions({ fingers: false });
  s.solveTakeFrame(0);
  const st: SolveStatus = s.status();
  const targets = bindJoints(s, (_name, _node) => ({ quaternion: { set() { /* host */ } }, position: { set() { /* host */ } } }));
  applyPose(targets, s.avatarRotations(), s.avatarRoot());
  const w = await SolverWorker.create();
  const a = await w.addAvatar({ performer: { bytes: take, name: 't.bvh' }, avatar: { bytes: vrm, name: 'a.vrm' } });
  const f = await w.solveTakeFrame(0);
  void generatedHasEveryDeclaredMethod;
  return [info.joints, st.contacts.length, a.avatarId, f.poses[0].rotations.length];
}
