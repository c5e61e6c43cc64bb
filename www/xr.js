// The page's live path: a WebXR session (immersive-vr, local-floor,
// hand-tracking) whose every frame — viewer pose and the 25 joints of each
// XRHand — goes to the Rust core as flat typed arrays (`app.xr_frame`),
// which estimates the performer and solves the avatars through the same
// path as takes.
//
// `/?xr=emulate` loads the `iwer` runtime (copied into pkg/iwer/ by
// www/scripts/build-web.sh, so a plain static host serves it) emulating a
// Meta Quest 3 with tracked hands, and offers hand poses: iwer's relaxed,
// pinch and point, plus fist and index-to-lips built here.
//
// `window.selftouch.xr`: { supported, active, enter(), end(), device (emulate
// only), setPose(side, name), placeHand(side, [x,y,z]), moveHead([x,y,z]),
// solveTimes(), paused, onFrame: null | (xrFrame, timeMs) => void, called after each
// solved XR frame }.
import { showError, showInfo, errorText } from './ui/messages.js';

const JOINTS = 25;
const JOINT_FLOATS = 8; // position, quaternion, radius (src/web/session/live.rs)

/** Pose names offered in emulate mode (iwer's `default` is the relaxed hand). */
export const HAND_POSES = ['relaxed', 'pinch', 'point', 'fist', 'lips'];

// ---- small vector helpers over plain arrays (no allocation on the hot path) ----
const sub = (a, b) => [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
const add = (a, b) => [a[0] + b[0], a[1] + b[1], a[2] + b[2]];
const scale = (a, k) => [a[0] * k, a[1] * k, a[2] * k];
const len = (a) => Math.hypot(a[0], a[1], a[2]);

/** Rotates `v` about the unit `axis` by `angle` radians (Rodrigues). */
function rotate(v, axis, angle) {
  const c = Math.cos(angle), s = Math.sin(angle);
  const d = axis[0] * v[0] + axis[1] * v[1] + axis[2] * v[2];
  const x = [axis[1] * v[2] - axis[2] * v[1], axis[2] * v[0] - axis[0] * v[2], axis[0] * v[1] - axis[1] * v[0]];
  return [0, 1, 2].map((i) => v[i] * c + x[i] * s + axis[i] * d * (1 - c));
}

/**
 * Writes the rotation of the column-major 4×4 matrix `m` (offset `o`) as a
 * unit quaternion x y z w into `out` at `k` (Shepperd's method).
 */
function quatFromMatrix(m, o, out, k) {
  const [m00, m10, m20, m01, m11, m21, m02, m12, m22] = [m[o], m[o + 1], m[o + 2], m[o + 4], m[o + 5], m[o + 6], m[o + 8], m[o + 9], m[o + 10]];
  const tr = m00 + m11 + m22;
  let x, y, z, w;
  if (tr > 0) {
    const s = Math.sqrt(tr + 1) * 2; w = 0.25 * s; x = (m21 - m12) / s; y = (m02 - m20) / s; z = (m10 - m01) / s;
  } else if (m00 > m11 && m00 > m22) {
    const s = Math.sqrt(1 + m00 - m11 - m22) * 2; w = (m21 - m12) / s; x = 0.25 * s; y = (m01 + m10) / s; z = (m02 + m20) / s;
  } else if (m11 > m22) {
    const s = Math.sqrt(1 + m11 - m00 - m22) * 2; w = (m02 - m20) / s; x = (m01 + m10) / s; y = 0.25 * s; z = (m12 + m21) / s;
  } else {
    const s = Math.sqrt(1 + m22 - m00 - m11) * 2; w = (m10 - m01) / s; x = (m02 + m20) / s; y = (m12 + m21) / s; z = 0.25 * s;
  }
  out[k] = x; out[k + 1] = y; out[k + 2] = z; out[k + 3] = w;
}

// ---- hand poses built from iwer's (left-hand joint matrices, column-major) ----
const FINGER_BASES = [5, 10, 15, 20]; // index, middle, ring, pinky metacarpal (XRHandJoint order)

/**
 * A copy of iwer hand pose `base` with digits flexed: per finger the
 * proximal, intermediate and distal joints rotate by `flex` (radians, three
 * values) about their own X axis, towards the palm (the spec's −Y side:
 * −Z along the bone turns towards −Y for a negative angle about X), each
 * rotation carrying every joint further out; the thumb's proximal and
 * distal joints by `thumb`.
 */
function flexedPose(base, names, flex, thumb) {
  const mats = names.map((n) => Array.from(base.jointTransforms[n].offsetMatrix));
  const bend = (chain, angles) => {
    angles.forEach((angle, i) => {
      const k = chain[i];
      const m = mats[k];
      const pivot = [m[12], m[13], m[14]];
      const axis = scale([m[0], m[1], m[2]], 1 / len([m[0], m[1], m[2]]));
      for (const j of chain.slice(i)) {
        const mj = mats[j];
        for (const c of [0, 4, 8]) {
          const r = rotate([mj[c], mj[c + 1], mj[c + 2]], axis, -angle);
          mj[c] = r[0]; mj[c + 1] = r[1]; mj[c + 2] = r[2];
        }
        if (j !== k) {
          const p = add(pivot, rotate(sub([mj[12], mj[13], mj[14]], pivot), axis, -angle));
          mj[12] = p[0]; mj[13] = p[1]; mj[14] = p[2];
        }
      }
    });
  };
  for (const b of FINGER_BASES) bend([b + 1, b + 2, b + 3, b + 4], flex);
  bend([2, 3, 4], thumb);
  const out = { jointTransforms: {} };
  names.forEach((n, i) => { out.jointTransforms[n] = { offsetMatrix: mats[i], radius: base.jointTransforms[n].radius }; });
  if (base.gripOffsetMatrix) out.gripOffsetMatrix = base.gripOffsetMatrix;
  return out;
}

const deg = (d) => (d * Math.PI) / 180;

/** Loads iwer and installs an emulated Quest 3 with hands; returns the device. */
async function installEmulator() {
  const iwer = await import('./pkg/iwer/iwer.module.js');
  // iwer shows the session's layer canvas in a container it makes full
  // screen; give it a small box instead so the page (mirror, panels) stays
  // visible: the emulated headset's own view, bottom right.
  const box = document.createElement('div');
  box.id = 'xr-headset-view';
  const device = new iwer.XRDevice(iwer.metaQuest3, { canvasContainer: box, visibilityMask: null });
  // Hidden until the layer renderer draws into it (see renderXrLayer): a
  // cleared layer shows nothing worth the space.
  Object.assign(box.style, { position: 'fixed', width: '', height: '', top: '', left: '', zIndex: '20', display: 'none' });
  box.title = 'emulated headset view (the XR layer)';
  device.installRuntime({ forceInstall: true });
  device.primaryInputMode = 'hand';
  for (const side of ['left', 'right']) {
    const hand = device.hands[side];
    const poses = hand[iwer.P_HAND_INPUT].poses;
    // iwer's pose files list the joints in XRHandJoint order.
    const jointNames = Object.keys(poses.default.jointTransforms);
    // A closed fist: knuckles 85°, middle joints 100°, end joints 65° (a
    // typical full fist), thumb folded 35° + 40° over the fingers.
    poses.fist ??= flexedPose(poses.default, jointNames, [deg(85), deg(100), deg(65)], [deg(35), deg(40)]);
    poses.lips ??= poses.point;
    poses.relaxed ??= poses.default;
  }
  return { iwer, device };
}

/**
 * Sets up the live path on `app`. Shows the "Enter XR" button when
 * `navigator.xr` supports immersive-vr (after installing the emulator in
 * emulate mode). Returns the state object also exposed as `window.selftouch.xr`.
 */
export async function setupXr(app, { emulate, onFrame } = {}) {
  const state = {
    supported: false,
    active: false,
    emulate: !!emulate,
    device: null,
    session: null,
    lastError: null,
    /** While true, XR frames keep coming but are not solved (the page holds its last state). */
    paused: false,
    enter: () => enter(),
    end: () => state.session?.end(),
    setPose: (side, name) => setPose(side, name),
    placeHand: (side, p, q) => placeHand(side, p, q),
    moveHead: (p, q) => moveHead(p, q),
    solveTimes: () => Array.from(app.xr_solve_times()),
  };
  const button = document.getElementById('enter-xr');
  const posePanel = document.getElementById('xr-poses');
  let lipsServo = { left: 0, right: 0 };

  if (emulate) {
    try {
      Object.assign(state, await installEmulator());
    } catch (e) {
      showError(`could not load the XR emulator (pkg/iwer): ${errorText(e)}`);
    }
  }
  try {
    // Bounded: a runtime that never answers must not hold up the page.
    const answer = navigator.xr ? navigator.xr.isSessionSupported('immersive-vr') : Promise.resolve(false);
    state.supported = !!(await Promise.race([answer, new Promise((r) => setTimeout(() => r(false), 3000))]));
  } catch { state.supported = false; }
  const calibration = document.getElementById('xr-calibration');
  if (calibration) calibration.hidden = !state.supported;
  if (button) {
    button.hidden = !state.supported;
    button.addEventListener('click', () => (state.active ? state.end() : enter()));
  }
  if (posePanel && state.device) {
    posePanel.hidden = false;
    for (const sel of posePanel.querySelectorAll('select[data-side]')) {
      sel.replaceChildren(...HAND_POSES.map((p) => { const o = document.createElement('option'); o.value = p; o.textContent = p === 'lips' ? 'index to lips' : p; return o; }));
      sel.addEventListener('change', () => setPose(sel.dataset.side, sel.value));
    }
    for (const box of posePanel.querySelectorAll('input[data-track]')) {
      box.addEventListener('change', () => { state.device.hands[box.dataset.track].connected = box.checked; });
    }
  }

  function setPose(side, name) {
    const hand = state.device?.hands[side];
    if (!hand) throw new Error('hand poses need /?xr=emulate');
    if (!HAND_POSES.includes(name)) throw new Error(`unknown hand pose '${name}' (known: ${HAND_POSES.join(', ')})`);
    hand.poseId = name === 'relaxed' ? 'default' : name;
    const sel = posePanel?.querySelector(`select[data-side="${side}"]`);
    if (sel) sel.value = name;
    hand.updatePinchValue?.(0);
    // Index to lips: the hand is moved (over the next frames) until the
    // performer's index tip is on its mouth, as a user would feel for it.
    lipsServo[side] = name === 'lips' ? 60 : 0;
    if (name === 'lips') {
      // Fingers up, palm towards the face: the hand's −Z (forward) turned to
      // +Y by 90° about X, then half a turn about Y: q = R_y(π)·R_x(π/2).
      const s = Math.SQRT1_2;
      hand.quaternion.set(0, s, -s, 0);
    }
  }
  function placeHand(side, p, q) {
    const hand = state.device?.hands[side];
    if (!hand) throw new Error('placing hands needs /?xr=emulate');
    hand.position.set(p[0], p[1], p[2]);
    if (q) hand.quaternion.set(q[0], q[1], q[2], q[3]);
  }
  function moveHead(p, q) {
    if (!state.device) throw new Error('moving the head needs /?xr=emulate');
    state.device.position.set(p[0], p[1], p[2]);
    if (q) state.device.quaternion.set(q[0], q[1], q[2], q[3]);
  }

  // Buffers reused every frame.
  const head = new Float32Array(7);
  const hands = { left: new Float32Array(JOINTS * JOINT_FLOATS), right: new Float32Array(JOINTS * JOINT_FLOATS) };
  const none = new Float32Array(0);
  const mats = new Float32Array(16 * JOINTS);
  const radii = new Float32Array(JOINTS);
  const jointSpaces = new WeakMap();

  /** Reads one XRHand into `out`; false when any joint is untracked. */
  function readHand(frame, hand, ref, out) {
    let spaces = jointSpaces.get(hand);
    if (!spaces) { spaces = Array.from(hand.values()); jointSpaces.set(hand, spaces); }
    if (spaces.length !== JOINTS) return false;
    if (!frame.fillPoses(spaces, ref, mats) || !frame.fillJointRadii(spaces, radii)) return false;
    for (let j = 0; j < JOINTS; j++) {
      const o = 16 * j, k = JOINT_FLOATS * j;
      out[k] = mats[o + 12]; out[k + 1] = mats[o + 13]; out[k + 2] = mats[o + 14];
      quatFromMatrix(mats, o, out, k + 3);
      out[k + 7] = radii[j];
    }
    return true;
  }

  /** Moves an emulated hand so the performer's index tip reaches its mouth (one step). */
  function servoLips(side, status) {
    const pts = status.xr.performerPoints;
    const tip = side === 'left' ? pts.leftIndexTip : pts.rightIndexTip;
    // Aim 5 mm in front of the mouth's centre (towards the viewer's forward, −Z).
    const goal = add(pts.mouth, [0, 0, -0.005]);
    const d = sub(goal, tip);
    const hand = state.device.hands[side];
    if (len(d) < 0.003) { lipsServo[side] = 0; return; }
    const step = len(d) > 0.3 ? scale(d, 0.3 / len(d)) : d;
    hand.position.set(hand.position.x + 0.8 * step[0], hand.position.y + 0.8 * step[1], hand.position.z + 0.8 * step[2]);
    lipsServo[side]--;
  }

  async function enter() {
    try {
      if (!navigator.xr) throw new Error('this browser has no WebXR (navigator.xr)');
      // The session's WebGL2 context (iwer supports WebGL layers only; the
      // headset render path is WebGL2-based).
      // In a real headset on wgpu's WebGL2 backend the layer is made on the
      // app's own context, so the renderer draws each eye straight into the
      // layer's framebuffer (renderXrLayer). Under the emulator (iwer moves the
      // layer context's canvas into its own container, which would take the
      // page's canvas away) and on WebGPU (no WebXR binding), a separate
      // context only clears the layer and the page canvas stays the mirror;
      // the eye path itself is tested by tests/browser/xrgl.test.mjs on a
      // real WebGL2 framebuffer.
      let gl = state.emulate ? null : (app.webgl_context?.() ?? null);
      const appGl = !!gl;
      if (gl) {
        await gl.makeXRCompatible();
      } else {
        const canvas = document.createElement('canvas');
        gl = canvas.getContext('webgl2', { xrCompatible: true });
      }
      if (!gl) throw new Error('no WebGL2 context for the XR layer');
      const session = await navigator.xr.requestSession('immersive-vr', { optionalFeatures: ['local-floor', 'hand-tracking'] });
      const layer = new XRWebGLLayer(session, gl);
      session.updateRenderState({ baseLayer: layer });
      let ref;
      try { ref = await session.requestReferenceSpace('local-floor'); } catch { ref = await session.requestReferenceSpace('local'); }
      app.xr_begin();
      Object.assign(state, { session, gl, layer, ref, appGl, active: true });
      if (button) button.textContent = 'Exit XR';
      session.addEventListener('end', () => {
        app.xr_end();
        Object.assign(state, { session: null, active: false });
        if (button) button.textContent = 'Enter XR';
        showInfo('Left XR: the take plays again');
      });
      showInfo(state.emulate ? 'In XR (emulated Quest 3 with hands)' : 'In XR');
      const onXrFrame = (t, frame) => {
        session.requestAnimationFrame(onXrFrame);
        if (state.paused) return;
        try {
          const pose = frame.getViewerPose(ref);
          if (pose) {
            const p = pose.transform.position, o = pose.transform.orientation;
            head[0] = p.x; head[1] = p.y; head[2] = p.z; head[3] = o.x; head[4] = o.y; head[5] = o.z; head[6] = o.w;
          } else {
            head.fill(NaN);
          }
          let left = none, right = none;
          for (const src of session.inputSources) {
            if (!src.hand || (src.handedness !== 'left' && src.handedness !== 'right')) continue;
            const buf = hands[src.handedness];
            if (readHand(frame, src.hand, ref, buf)) {
              if (src.handedness === 'left') left = buf; else right = buf;
            }
          }
          app.xr_frame(t / 1000, head, left, right, none);
          renderXrLayer(app, frame, state);
          if (state.device && (lipsServo.left > 0 || lipsServo.right > 0)) {
            const s = app.status();
            for (const side of ['left', 'right']) if (lipsServo[side] > 0) servoLips(side, s);
          }
          onFrame?.(frame, t);
          state.onFrame?.(frame, t);
        } catch (e) {
          state.lastError = errorText(e);
        }
      };
      session.requestAnimationFrame(onXrFrame);
    } catch (e) {
      state.lastError = errorText(e);
      showError(`could not enter XR: ${errorText(e)}`);
      throw e;
    }
  }

  return state;
}

/**
 * The in-headset render hook: the one place where the frame is drawn into
 * the XR layer. On the WebGL2 backend (`state.appGl`) the app solves the
 * frame and draws every view of `frame.getViewerPose` into the layer's
 * framebuffer (`App.render_xr_view`, the mirror or first-person mode); when
 * that framebuffer is null (iwer, inline sessions) it is the page canvas
 * itself, so the page shows the headset's image. Otherwise (WebGPU) the
 * layer is cleared and the page canvas draws the desktop mirror.
 */
export function renderXrLayer(app, frame, state) {
  const { gl, layer, ref } = state;
  if (state.appGl) {
    const pose = frame.getViewerPose(ref);
    if (pose) {
      app.set_xr_viewer(pose.transform.matrix);
      app.solve_xr_frame();
      pose.views.forEach((view, i) => {
        const vp = layer.getViewport(view);
        app.render_xr_view(layer.framebuffer, layer.framebufferWidth, layer.framebufferHeight,
          vp.x, vp.y, vp.width, vp.height, view.transform.inverse.matrix, view.projectionMatrix, i === 0);
      });
      state.layerViews = (state.layerViews ?? 0) + pose.views.length;
      return;
    }
  }
  gl.bindFramebuffer(gl.FRAMEBUFFER, layer.framebuffer);
  gl.clearColor(0.09, 0.1, 0.12, 1);
  gl.clear(gl.COLOR_BUFFER_BIT | gl.DEPTH_BUFFER_BIT);
  // The desktop mirror may take at most about half of the time: where
  // drawing is slow (software GL) the XR frames in between still run at
  // the session's rate, so the live solve and its fades see real time steps.
  const now = performance.now();
  const m = (state.mirror ??= { nextMs: 0, costMs: 0 });
  if (now >= m.nextMs) {
    app.frame();
    const end = performance.now();
    m.costMs = end - now;
    m.nextMs = end + m.costMs;
  }
}
