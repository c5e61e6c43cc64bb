/**
 * selftouch-solver: self-contact retargeting (Delahaye, Herbelin & Boulic)
 * for your own avatar in three.js, Babylon or any WebGL/WebGPU engine.
 *
 * Units and spaces: metres, seconds; quaternions are `x, y, z, w`.
 * Input frames are the performer skeleton's local joint rotations (its joint
 * order: `performerJointNames()`). Output rotations are the avatar's local
 * joint rotations in **raw glTF node space**: exactly what the avatar file's
 * node `rotation` fields would hold, one per joint in `avatarJointNames()`
 * order (the file's node names; `avatarJointNodes()` gives the glTF node
 * indices). The root joint's translation is in its parent's (scene) space.
 *
 * - three.js (`GLTFLoader`, three-vrm): write them into the glTF nodes'
 *   `quaternion` (three-vrm: the *raw* bones; set
 *   `vrm.humanoid.autoUpdateHumanBones = false` so `vrm.update()` does not
 *   overwrite them from the normalized bones). GLTFLoader renames nodes
 *   (`PropertyBinding.sanitizeNodeName`, `_1` suffixes for duplicates): look
 *   them up by node index through `gltf.parser.associations`.
 * - Babylon.js: its glTF loader keeps every node's raw local transform and
 *   puts the right-handed → left-handed conversion in one extra parent node
 *   `__root__` (rotation 180° about Y, scale (1, 1, −1)). So write the
 *   rotations unchanged into `scene.getTransformNodeByName(name)
 *   .rotationQuaternion` (skinned bones follow their linked transform
 *   nodes) and the root translation into the root joint's `position`; do
 *   **not** convert handedness yourself, and keep `__root__` as loaded. If
 *   you load with the right-handed scene option (`scene.useRightHandedSystem
 *   = true`) there is no `__root__` flip and the values also apply as is.
 *
 * Precondition for "raw node space": the file's node pose is its bind pose
 * (VRM files are authored so; a glTF whose inverse bind matrices disagree
 * with its nodes gets rotations relative to the bind pose).
 */

/** What was loaded (performer or avatar). */
export interface CharacterInfo {
  name: string;
  /** Joint count; a rotation array has 4 × joints floats. */
  joints: number;
  /** 'mesh' (body model fitted to the mesh), 'anthropometric' or 'calibration'. */
  bodySource: 'mesh' | 'anthropometric' | 'calibration';
  /** Standing height, metres. */
  standingHeightM: number;
}

/** A loaded take. */
export interface TakeInfo {
  name: string;
  frames: number;
  /** Seconds per frame. */
  frameTimeS: number;
}

/** A target within 1 cm of the avatar's surface. */
export interface Contact {
  target: string;
  element: string;
  /** Metres. */
  distanceM: number;
}

/** The last solve. */
export interface SolveStatus {
  method: Method;
  /** Avatar solve wall time, µs. */
  solveMicros: number;
  /** Performer encoding wall time, µs (shared by the avatars of one performer). */
  encodeMicros: number;
  iterations: number;
  fingerIterations: number;
  contacts: Contact[];
  /** Degraded parts ('left_hand', 'repaired_input', 'solver_fallback', …). */
  degraded: string[];
}

export type Method = 'egocentric' | 'direct' | 'scaled-ik';

/** Live switches; missing fields stay true. */
export interface Options {
  fingers?: boolean;
  filter?: boolean;
  footLock?: boolean;
  warmStart?: boolean;
}

/** Loads the wasm once (default: selftouch_solver_bg.wasm beside this file). */
export function init(wasm?: string | URL | Request | Response | BufferSource | WebAssembly.Module): Promise<unknown>;

/**
 * One performer retargeted onto one avatar. Every method that can fail
 * throws an `Error` whose message says where and what (e.g. `glTF accessor
 * 7: ...`); nothing panics. Call `free()` when done (or `using`).
 */
export class Solver {
  constructor();
  free(): void;
  /**
   * The performer: a take (BVH, VRMA, GLB/VRM with an animation: its first
   * take also becomes the current take) or a rigged model (GLB/VRM) for live
   * frames; optional `selftouch calibrate` JSON for its skeleton.
   */
  loadPerformer(bytes: Uint8Array, name: string, calibrationJson?: string | null): CharacterInfo;
  /** The avatar (GLB/VRM bytes): calibrated from its mesh unless a calibration JSON is given. */
  loadAvatar(bytes: Uint8Array, name: string, calibrationJson?: string | null): CharacterInfo;
  /** A take for the current performer (same skeleton). */
  loadTake(bytes: Uint8Array, name: string): TakeInfo;
  setMethod(method: Method): void;
  setOptions(options: Options): void;
  /** One live frame: 4 floats per performer joint, root x, y, z (m), time (s, increasing). */
  solveFrame(rotations: Float32Array, root: Float32Array, timeS: number): void;
  /** One live frame as remote-view wire bytes (a performer frame; tracking bits honoured). */
  solveWireFrame(bytes: Uint8Array): void;
  /** Frame `index` of the current take, live (play in order for the filters). */
  solveTakeFrame(index: number): void;
  /** The whole take with look-ahead; returns its frame count. */
  solveTakeOffline(): number;
  /** Makes offline frame `index` the output. */
  offlineFrame(index: number): void;
  /** Forgets the temporal history (filters, foot locks, warm start). */
  reset(): void;
  /** Output: x, y, z, w per avatar joint, raw node space (a fresh copy). */
  avatarRotations(): Float32Array;
  /** Output: the root joint's translation, metres. */
  avatarRoot(): Float32Array;
  /** The avatar file's node names, in output order. */
  avatarJointNames(): string[];
  /** The avatar file's glTF node indices, in output order. */
  avatarJointNodes(): Uint32Array;
  /** The performer's joint names, in input order. */
  performerJointNames(): string[];
  takeInfo(): TakeInfo | undefined;
  status(): SolveStatus;
}

/** A node of the host engine: three.js `Object3D` or Babylon `TransformNode`. */
export interface HostNode {
  quaternion?: { set(x: number, y: number, z: number, w: number): unknown };
  rotationQuaternion?: { set(x: number, y: number, z: number, w: number): unknown } | null;
  position: { set(x: number, y: number, z: number): unknown };
}

/** The host nodes of the avatar's joints, in output order (`lookup(name, glTF node index)`). */
export function bindJoints<T>(solver: Solver, lookup: (name: string, node: number) => T | undefined): (T | undefined)[];

/** Writes rotations (and the root translation into `targets[0]`); returns the count written. */
export function applyPose(targets: (HostNode | undefined)[], rotations: Float32Array, root?: Float32Array): number;

/** File bytes and the name errors are reported under. */
export interface FileInput {
  bytes: Uint8Array;
  name: string;
  /** `selftouch calibrate` JSON for this skeleton (skips calibration). */
  calibration?: string;
}

/** One avatar for the worker: its performer (with or without a take), avatar, method. */
export interface AvatarSpec {
  performer: FileInput;
  avatar: FileInput;
  take?: FileInput;
  method?: Method;
  options?: Options;
}

/** What the worker loaded. */
export interface AddedAvatar {
  avatarId: number;
  performer: CharacterInfo;
  avatar: CharacterInfo;
  take: TakeInfo | null;
  jointNames: string[];
  jointNodes: Uint32Array;
}

/** One avatar's output of a worker solve. */
export interface WorkerPose {
  avatarId: number;
  rotations: Float32Array;
  root: Float32Array;
  /** This avatar's solve, ms (worker clock). */
  ms: number;
  status: SolveStatus;
}

/** A worker solve of every avatar. */
export interface WorkerFrame {
  poses: WorkerPose[];
  /** The whole solve in the worker, ms. */
  workerMs: number;
}

/** Many solvers in a Web Worker (module worker). */
export class SolverWorker {
  /** Main-thread time spent posting requests and handling replies so far, ms. */
  mainThreadMs: number;
  static create(options?: { workerUrl?: string | URL; wasm?: string | URL }): Promise<SolverWorker>;
  addAvatar(spec: AvatarSpec): Promise<AddedAvatar>;
  removeAvatar(avatarId: number): Promise<object>;
  configure(avatarId: number, settings: { method?: Method; options?: Options }): Promise<object>;
  /** Every solver forgets its temporal history (e.g. when a take loops). */
  reset(): Promise<object>;
  solveTakeFrame(index: number): Promise<WorkerFrame>;
  solveFrame(rotations: Float32Array, root: Float32Array, timeS: number): Promise<WorkerFrame>;
  solveWireFrame(bytes: Uint8Array): Promise<WorkerFrame>;
  terminate(): void;
}
