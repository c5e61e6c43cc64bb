// The selftouch-solver package driving a three.js + three-vrm avatar: the
// integrator's side of the embedding (see the README section "Embedding in
// three.js / Babylon"). Query: ?avatar=<GLB/VRM URL>&take=<BVH URL>&worker=1
// (solve in a Web Worker), &idle (load, draw once, do not animate). `window.embedExample` is for tests and the console.
import * as THREE from 'three';
import { GLTFLoader } from 'three/addons/loaders/GLTFLoader.js';
import { VRMLoaderPlugin, VRMUtils } from '@pixiv/three-vrm';
import { init, Solver, SolverWorker, bindJoints, applyPose } from 'selftouch-solver';

const ASSETS = new URL('../pkg/embed/assets/', import.meta.url);
const params = new URLSearchParams(location.search);
const avatarUrl = new URL(params.get('avatar') ?? 'avatars/ogre.glb', ASSETS);
const takeUrl = new URL(params.get('take') ?? 'takes/hand_on_belly.bvh', ASSETS);
const useWorker = params.get('worker') === '1';
const idle = params.has('idle'); // load and draw once, do not animate (measurements)
const info = document.getElementById('info');

const state = { ready: false, error: null, mode: useWorker ? 'worker' : 'main', avatar: null, take: null, joints: 0, bound: 0, frame: -1, solved: 0, solveMs: null, contacts: 0 };
let bones = [];
let names = [];

const fetchBytes = async (url) => {
  const r = await fetch(url);
  if (!r.ok) throw new Error(`${url}: HTTP ${r.status}`);
  return new Uint8Array(await r.arrayBuffer());
};
const fileName = (url) => decodeURIComponent(url.pathname.split('/').pop());

// --- three.js scene -------------------------------------------------------
const canvas = document.getElementById('canvas');
const renderer = new THREE.WebGLRenderer({ canvas, antialias: true });
renderer.setPixelRatio(1);
const scene = new THREE.Scene();
scene.background = new THREE.Color(0x20242b);
const camera = new THREE.PerspectiveCamera(35, 1, 0.05, 50);
scene.add(new THREE.HemisphereLight(0xffffff, 0x445566, 1.6));
const sun = new THREE.DirectionalLight(0xffffff, 1.5);
sun.position.set(1, 3, 2);
scene.add(sun);
const floor = new THREE.Mesh(new THREE.CircleGeometry(1.5, 48), new THREE.MeshStandardMaterial({ color: 0x3a4048 }));
floor.rotation.x = -Math.PI / 2;
scene.add(floor);
function resize() {
  const w = canvas.clientWidth, h = canvas.clientHeight;
  renderer.setSize(w, h, false);
  camera.aspect = w / Math.max(1, h);
  camera.updateProjectionMatrix();
}
addEventListener('resize', resize);

/** Loads a GLB/VRM with three-vrm; returns { gltf, vrm, nodes: glTF node index → Object3D }. */
async function loadVrm(bytes) {
  const loader = new GLTFLoader();
  loader.register((parser) => new VRMLoaderPlugin(parser, { autoUpdateHumanBones: false }));
  const gltf = await loader.parseAsync(bytes.slice().buffer, '');
  const vrm = gltf.userData.vrm ?? null;
  if (vrm?.meta?.metaVersion === '0') VRMUtils.rotateVRM0(vrm); // turns the scene, not a joint
  if (vrm) vrm.humanoid.autoUpdateHumanBones = false; // we drive the raw bones
  const nodes = new Map();
  gltf.scene.traverse((o) => {
    const a = gltf.parser.associations.get(o);
    if (a?.nodes !== undefined && !nodes.has(a.nodes)) nodes.set(a.nodes, o);
  });
  return { gltf, vrm, nodes };
}

function frameCamera(object) {
  const box = new THREE.Box3().setFromObject(object);
  const size = box.getSize(new THREE.Vector3());
  const center = box.getCenter(new THREE.Vector3());
  const d = Math.max(size.y, size.x) * 1.9 + 0.5;
  camera.position.set(center.x + d * 0.35, center.y + size.y * 0.1, center.z + d);
  camera.lookAt(center);
}

// --- the solver: in this thread or in a worker -----------------------------
let driver; // { solve(index) → Promise<{rotations, root, ms, status}> }

async function mainThreadDriver(take, avatar) {
  await init();
  const s = new Solver();
  s.loadPerformer(take, fileName(takeUrl));
  const a = s.loadAvatar(avatar, fileName(avatarUrl));
  return {
    solver: s, avatarInfo: a, take: s.takeInfo(), names: s.avatarJointNames(), nodes: s.avatarJointNodes(),
    async solve(i) {
      const t0 = performance.now();
      s.solveTakeFrame(i);
      return { rotations: s.avatarRotations(), root: s.avatarRoot(), ms: performance.now() - t0, status: s.status() };
    },
    reset() { s.reset(); },
  };
}

async function workerDriver(take, avatar) {
  const w = await SolverWorker.create();
  const added = await w.addAvatar({ performer: { bytes: take, name: fileName(takeUrl) }, avatar: { bytes: avatar, name: fileName(avatarUrl) } });
  return {
    worker: w, avatarInfo: added.avatar, take: added.take, names: added.jointNames, nodes: added.jointNodes,
    async solve(i) {
      const f = await w.solveTakeFrame(i);
      const p = f.poses[0];
      return { rotations: p.rotations, root: p.root, ms: p.ms, status: p.status };
    },
    reset() { return w.reset(); },
  };
}

async function start() {
  const [avatarBytes, takeBytes] = await Promise.all([fetchBytes(avatarUrl), fetchBytes(takeUrl)]);
  const { vrm, gltf, nodes } = await loadVrm(avatarBytes);
  scene.add(gltf.scene);
  resize();
  frameCamera(gltf.scene);
  driver = await (useWorker ? workerDriver : mainThreadDriver)(takeBytes, avatarBytes);
  names = driver.names;
  // The solver's joints, bound to three.js objects by glTF node index.
  bones = names.map((_, i) => nodes.get(driver.nodes[i]));
  state.avatar = driver.avatarInfo.name;
  state.take = driver.take;
  state.joints = names.length;
  state.bound = bones.filter(Boolean).length;
  state.ready = true;
  let last = performance.now();
  let busy = false;
  let next = 0;
  if (idle) { renderer.render(scene, camera); info.textContent = `${state.avatar} loaded (idle)`; return; }
  renderer.setAnimationLoop(async () => {
    const now = performance.now();
    const dt = (now - last) / 1000;
    last = now;
    if (!busy) {
      busy = true;
      try {
        const out = await driver.solve(next);
        applyPose(bones, out.rotations, out.root);
        state.frame = next;
        state.solved++;
        state.solveMs = out.ms;
        state.contacts = out.status.contacts.length;
        next = (next + 1) % state.take.frames;
        if (next === 0) await driver.reset();
      } catch (e) {
        fail(e);
      }
      busy = false;
    }
    vrm?.update(dt);
    renderer.render(scene, camera);
    info.textContent = `${state.avatar} · ${state.take.name} frame ${state.frame}/${state.take.frames} · ${state.mode} thread · solve ${state.solveMs?.toFixed(2)} ms · contacts ${state.contacts} · ${state.bound}/${state.joints} joints bound`;
  });
}

function fail(e) {
  state.error = e?.message ?? String(e);
  info.textContent = `error: ${state.error}`;
  console.error(e);
  renderer.setAnimationLoop(null);
}

/** Each solver joint's rotation as three.js holds it now (read back from the objects). */
function boneRotations() {
  const out = {};
  bones.forEach((b, i) => { if (b) out[names[i]] = b.quaternion.toArray(); });
  return out;
}

/**
 * The same take frames solved in this thread and in a worker from the same
 * bytes: the largest absolute difference of any output float, and how many
 * floats were compared.
 */
async function compareWorker(frames = 30) {
  const [avatar, take] = await Promise.all([fetchBytes(avatarUrl), fetchBytes(takeUrl)]);
  await init();
  const s = new Solver();
  s.loadPerformer(take, fileName(takeUrl));
  s.loadAvatar(avatar, fileName(avatarUrl));
  const w = await SolverWorker.create();
  await w.addAvatar({ performer: { bytes: take, name: fileName(takeUrl) }, avatar: { bytes: avatar, name: fileName(avatarUrl) } });
  let maxDiff = 0, compared = 0, moved = 0;
  const first = s.avatarRotations();
  try {
    for (let i = 0; i < frames; i++) {
      s.solveTakeFrame(i);
      const a = s.avatarRotations();
      const b = (await w.solveTakeFrame(i)).poses[0].rotations;
      if (a.length !== b.length) throw new Error(`lengths differ: ${a.length} vs ${b.length}`);
      for (let k = 0; k < a.length; k++) {
        maxDiff = Math.max(maxDiff, Math.abs(a[k] - b[k]));
        moved = Math.max(moved, Math.abs(a[k] - first[k]));
      }
      compared += a.length;
    }
  } finally {
    s.free();
    w.terminate();
  }
  return { maxDiff, compared, moved };
}

/**
 * Cost per avatar: for each count, `count` avatars (the project's five,
 * cycled) solved over `frames` take frames in this thread and in one worker.
 * Medians over the frames (after `warmup`), ms, and the fastest frame of
 * each (the floor when the machine is shared).
 */
async function measure({ counts = [1, 4, 8], frames = 60, warmup = 5 } = {}) {
  const list = ['child', 'man', 'ogre', 'performer', 'woman'];
  const take = await fetchBytes(takeUrl);
  const avatars = await Promise.all(list.map((n) => fetchBytes(new URL(`avatars/${n}.glb`, ASSETS))));
  await init();
  const median = (v) => { const s = [...v].sort((a, b) => a - b); return s.length % 2 ? s[(s.length - 1) / 2] : (s[s.length / 2 - 1] + s[s.length / 2]) / 2; };
  const results = [];
  const w = await SolverWorker.create();
  const solvers = [];
  const ids = [];
  let loadMs = 0;
  for (const n of counts) {
    while (solvers.length < n) {
      const k = solvers.length % list.length;
      const t0 = performance.now();
      const s = new Solver();
      s.loadPerformer(take, 'hand_on_belly.bvh');
      s.loadAvatar(avatars[k], `${list[k]}.glb`);
      loadMs = Math.max(loadMs, performance.now() - t0);
      solvers.push(s);
      ids.push((await w.addAvatar({ performer: { bytes: take, name: 'hand_on_belly.bvh' }, avatar: { bytes: avatars[k], name: `${list[k]}.glb` } })).avatarId);
    }
    solvers.forEach((s) => s.reset());
    await w.reset();
    const main = [], round = [], inWorker = [], mainSide = [];
    for (let i = 0; i < warmup + frames; i++) {
      let t0 = performance.now();
      for (const s of solvers) { s.solveTakeFrame(i); s.avatarRotations(); }
      const m = performance.now() - t0;
      const before = w.mainThreadMs;
      t0 = performance.now();
      const f = await w.solveTakeFrame(i);
      const r = performance.now() - t0;
      if (i >= warmup) { main.push(m); round.push(r); inWorker.push(f.workerMs); mainSide.push(w.mainThreadMs - before); }
    }
    results.push({
      avatars: n, frames,
      mainThreadMsPerFrame: median(main),
      workerMsPerFrame: median(inWorker),
      workerMsPerAvatar: median(inWorker) / n,
      roundTripMs: median(round),
      mainThreadMsWithWorker: median(mainSide),
      mainThreadMsSaved: median(main) - median(mainSide),
      // Fastest frames: the floor when no other process takes the cores.
      minMainThreadMsPerFrame: Math.min(...main),
      minWorkerMsPerFrame: Math.min(...inWorker),
      minMainThreadMsWithWorker: Math.min(...mainSide),
    });
  }
  solvers.forEach((s) => s.free());
  w.terminate();
  return { results, slowestAvatarLoadMs: loadMs };
}

window.embedExample = { status: () => ({ ...state }), boneRotations, compareWorker, measure };
start().catch(fail);
