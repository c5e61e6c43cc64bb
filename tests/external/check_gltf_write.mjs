// External check of the glTF writers' outputs (not run by `cargo test`):
// the Khronos glTF validator must report no errors and no warnings, and
// three-vrm must load the VRM and the VRMAs and read the VRMA the way the
// VRMC_vrm_animation spec says (normalised = W·L⁻¹·local·W⁻¹).
//
// Run (Node 20; packages into any scratch folder, not the repository):
//   mkdir -p /tmp/gltfcheck/out && cd /tmp/gltfcheck && npm init -y
//   npm install gltf-validator@2.0.0-dev.3.10 three@0.187.0 @pixiv/three-vrm@3.5.5 @pixiv/three-vrm-animation@3.5.5
//   SELFTOUCH_DUMP_DIR=/tmp/gltfcheck/out cargo test --test gltf_write
//   cp <repo>/tests/external/check_gltf_write.mjs /tmp/gltfcheck/ && node /tmp/gltfcheck/check_gltf_write.mjs /tmp/gltfcheck/out
// Exit status 1 on any failure.
import validator from 'gltf-validator';
import * as THREE from 'three';
import { GLTFLoader } from 'three/examples/jsm/loaders/GLTFLoader.js';
import { VRMLoaderPlugin } from '@pixiv/three-vrm';
import { VRMAnimationLoaderPlugin, createVRMAnimationClip } from '@pixiv/three-vrm-animation';
import fs from 'fs';
import path from 'path';

const dir = process.argv[2];
let failed = false;
const check = (ok, what) => { console.log(ok ? 'ok  ' : 'FAIL', what); if (!ok) failed = true; };

for (const f of ['box.glb', 'humanoid.vrm', 'wave.vrma', 'wave_root.vrma']) {
  const r = await validator.validateBytes(new Uint8Array(fs.readFileSync(path.join(dir, f))), { maxIssues: 100 });
  for (const m of r.issues.messages) if (m.severity <= 1) console.log('   ', m.code, m.pointer, m.message);
  check(r.issues.numErrors === 0 && r.issues.numWarnings === 0, `${f}: Khronos validator, 0 errors and 0 warnings`);
}

// Node has no image decoding: stand-ins good enough for GLTFLoader's texture path.
globalThis.self = globalThis;
globalThis.createImageBitmap = async () => ({ width: 1, height: 1, close() {} });
const realFetch = globalThis.fetch;
globalThis.fetch = async (u, o) => (String(u).startsWith('blob:') ? new Response(new Blob([new Uint8Array(1)])) : realFetch(u, o));
function load(file) {
  const loader = new GLTFLoader();
  loader.register((p) => new VRMLoaderPlugin(p));
  loader.register((p) => new VRMAnimationLoaderPlugin(p));
  const b = fs.readFileSync(path.join(dir, file));
  return new Promise((res, rej) => loader.parse(b.buffer.slice(b.byteOffset, b.byteOffset + b.byteLength), '', res, rej));
}

const vrm = (await load('humanoid.vrm')).userData.vrm;
check(vrm && vrm.meta.metaVersion === '1' && Object.keys(vrm.humanoid.humanBones).length === 17, 'humanoid.vrm: three-vrm reads VRM 1.0 with 17 bones');

const a = (await load('wave.vrma')).userData.vrmAnimations[0];
check(a.humanoidTracks.rotation.size === 16 && a.humanoidTracks.translation.size === 1, 'wave.vrma: 16 rotation tracks, 1 translation track');
const mixer = new THREE.AnimationMixer(vrm.scene);
mixer.clipAction(createVRMAnimationClip(a, vrm)).play();
mixer.update(0.1); // frame 3 at 30 fps
vrm.update(0);
// Expected values from the test's fixture (tests/gltf_write.rs, humanoid_take):
// hips at rest (0, 0.9, 0) plus 3 × (0.02, 0.01, -0.03); leftUpperArm (joint 9,
// rest Ry(0.3)) local = Ry(0.3)·Δ with Δ = 0.285 rad about (1, 3.33, 0.5), so
// normalised = W·L⁻¹·local·W⁻¹ = Ry(0.3)·Δ·Ry(−0.3).
const hips = vrm.humanoid.getNormalizedBoneNode('hips').position;
check(hips.distanceTo(new THREE.Vector3(0.06, 0.93, -0.09)) < 1e-4, `wave.vrma: hips position ${hips.toArray()}`);
const ry = (x) => new THREE.Quaternion().setFromAxisAngle(new THREE.Vector3(0, 1, 0), x);
const d = new THREE.Quaternion().setFromAxisAngle(new THREE.Vector3(1, 3.33, 0.5).normalize(), 0.285);
const want = ry(0.3).multiply(d).multiply(ry(-0.3));
const got = vrm.humanoid.getNormalizedBoneNode('leftUpperArm').quaternion;
check(Math.abs(Math.abs(got.dot(want)) - 1) < 1e-6, `wave.vrma: leftUpperArm normalised rotation ${got.toArray()}`);

const b = (await load('wave_root.vrma')).userData.vrmAnimations[0];
check(b.humanoidTracks.rotation.size === 16 && b.humanoidTracks.translation.size === 1, 'wave_root.vrma: 16 rotation tracks, 1 translation track');
process.exit(failed ? 1 : 0);
