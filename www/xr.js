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
// In the session the headset image is drawn exactly as a headset would:
// the XRWebGLLayer is made on the app's own WebGL2 context (`?backend=webgl2`;
// `?xr=emulate` picks WebGL2), and every view of `getViewerPose` is drawn by
// `App.render_xr_view` into `layer.framebuffer` (null under iwer: the
// canvas's default framebuffer) at the layer's viewport, in the mirror
// (default) or first person (`setMode`). iwer shows the layer's canvas — the
// page canvas — in its own container while the session runs (here placed
// over the page's view area, so the panels stay usable) and gives it back
// on `end`, when the page draws the desktop view again.
// Controllers: each input source with a `gripSpace` and no hand gives its
// grip pose (`app.xr_frame`'s `grips`); the Rust estimator turns it into
// the wrist (src/live/estimate.rs, `grip_hand_frame`).
//
// `window.selftouch.xr`: { supported, active, enter(), end(), device (emulate
// only), setPose(side, name), placeHand(side, [x,y,z]), moveHead([x,y,z]),
// setMode('mirror' | 'first-person'), mode, setInputMode('hand' | 'controller')
// (emulate), placeController(side, p, q), pressController(side, trigger, squeeze)
// (emulate, values 0..1), solveTimes(),
// frameTimes() (ms of each session frame callback: input + solve + draw),
// drawTimes() (ms of its draw part), paused, onFrame: null | (xrFrame, timeMs)
// => void, called after each solved and drawn XR frame }.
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
  // iwer moves the layer context's canvas (the page canvas: the layer is on
  // the app's context) into a container it makes full screen above
  // everything; the container is ours and is placed over the page's view
  // area during the session (placeHeadsetView), so the panels stay usable.
  const box = document.createElement('div');
  box.id = 'xr-session-view';
  // Stereo, as a headset: both eyes side by side in the layer (iwer's default is mono).
  const device = new iwer.XRDevice(iwer.metaQuest3, { canvasContainer: box, visibilityMask: null, stereoEnabled: true });
  box.title = 'emulated headset: both eyes of the XR layer';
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
    /** While true, XR frames keep coming but are not solved (the page holds its last state; the layer still shows it). */
    paused: false,
    enter: () => enter(),
    end: () => state.session?.end(),
    setPose: (side, name) => setPose(side, name),
    placeHand: (side, p, q) => placeHand(side, p, q),
    moveHead: (p, q) => moveHead(p, q),
    solveTimes: () => Array.from(app.xr_solve_times()),
    mode: 'mirror',
    setMode: (mode) => { app.set_xr_mode(mode); state.mode = mode; const sel = document.getElementById('xr-mode'); if (sel) sel.value = mode; },
    setInputMode: (mode) => {
      if (!state.device) throw new Error('input modes need /?xr=emulate');
      if (mode !== 'hand' && mode !== 'controller') throw new Error(`unknown input mode '${mode}' (hand or controller)`);
      state.device.primaryInputMode = mode;
    },
    placeController: (side, p, q) => {
      const c = state.device?.controllers[side];
      if (!c) throw new Error('controllers need /?xr=emulate');
      c.position.set(p[0], p[1], p[2]);
      if (q) c.quaternion.set(q[0], q[1], q[2], q[3]);
    },
    pressController: (side, trigger, squeeze) => {
      const c = state.device?.controllers[side];
      if (!c) throw new Error('controllers need /?xr=emulate');
      c.updateButtonValue('trigger', trigger);
      c.updateButtonValue('squeeze', squeeze);
    },
    frameTimes: () => Array.from(frameMs),
    drawTimes: () => Array.from(drawMs),
  };
  // Per-frame costs of the session's callback (ms), the last TIMES frames.
  const TIMES = 600;
  const frameMs = [];
  const drawMs = [];
  const keep = (list, v) => { list.push(v); if (list.length > TIMES) list.shift(); };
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
    if (state.supported && !document.getElementById('xr-mode')) {
      // Mirror (default) or first person, switchable before or during the session.
      const sel = document.createElement('select');
      sel.id = 'xr-mode';
      sel.title = 'what the headset shows: the avatar in a mirror, or the avatar\'s body from its own eyes';
      for (const [v, t] of [['mirror', 'XR: mirror'], ['first-person', 'XR: first person']]) {
        const o = document.createElement('option'); o.value = v; o.textContent = t; sel.append(o);
      }
      sel.addEventListener('change', () => { try { state.setMode(sel.value); } catch (e) { showError(errorText(e)); } });
      button.after(sel);
    }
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
  // Left then right grip pose (NaN = absent), then left trigger, left squeeze,
  // right trigger, right squeeze (src/web/session/live.rs).
  const grips = new Float32Array(18);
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

  /**
   * Writes the grip pose of controller `src` (gripSpace, no hand) of side
   * `c` (0 left, 1 right) and its trigger and squeeze values
   * (`xr-standard` buttons 0 and 1); false without a grip pose.
   */
  function readGrip(frame, src, ref, c) {
    const pose = src.gripSpace ? frame.getPose(src.gripSpace, ref) : null;
    if (!pose) return false;
    const k = 7 * c, p = pose.transform.position, o = pose.transform.orientation;
    grips[k] = p.x; grips[k + 1] = p.y; grips[k + 2] = p.z;
    grips[k + 3] = o.x; grips[k + 4] = o.y; grips[k + 5] = o.z; grips[k + 6] = o.w;
    const b = src.gamepad?.buttons;
    grips[14 + 2 * c] = b?.[0]?.value ?? 0;
    grips[15 + 2 * c] = b?.[1]?.value ?? 0;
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
      // The layer is made on the app's own WebGL2 context (the one wgpu draws
      // with), so every eye is drawn straight into the layer's framebuffer
      // (renderXrLayer); iwer (WebGL layers only) then shows that context's
      // canvas — the page canvas — as the headset image and gives it back on
      // end. On WebGPU there is no WebXR binding: a separate context only
      // clears the layer and the page canvas stays the desktop mirror.
      let gl = app.webgl_context?.() ?? null;
      const appGl = !!gl;
      if (gl) {
        await gl.makeXRCompatible();
      } else {
        showInfo('XR on WebGPU: the headset shows an empty layer (open with ?backend=webgl2 to draw the avatar in it)');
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
      app.recentre_xr_mirror?.();
      Object.assign(state, { session, gl, layer, ref, appGl, active: true });
      placeHeadsetView(state);
      const onResize = () => placeHeadsetView(state);
      window.addEventListener('resize', onResize);
      if (button) button.textContent = 'Exit XR';
      session.addEventListener('end', () => {
        window.removeEventListener('resize', onResize);
        app.xr_end();
        Object.assign(state, { session: null, active: false });
        // iwer has put the page canvas back (size, parent, and removed its
        // container); the main loop draws the desktop view again.
        if (button) button.textContent = 'Enter XR';
        showInfo('Left XR: the take plays again');
      });
      showInfo(state.emulate ? 'In XR (emulated Quest 3 with hands)' : 'In XR');
      const onXrFrame = (t, frame) => {
        session.requestAnimationFrame(onXrFrame);
        if (state.paused) {
          // Not solved, but still drawn (the last solve): a headset needs every
          // frame's image, and iwer clears the canvas at each frame's start.
          try { renderXrLayer(app, frame, state); } catch (e) { state.lastError = errorText(e); }
          return;
        }
        const t0 = performance.now();
        try {
          const pose = frame.getViewerPose(ref);
          if (pose) {
            const p = pose.transform.position, o = pose.transform.orientation;
            head[0] = p.x; head[1] = p.y; head[2] = p.z; head[3] = o.x; head[4] = o.y; head[5] = o.z; head[6] = o.w;
          } else {
            head.fill(NaN);
          }
          let left = none, right = none, anyGrip = false;
          grips.fill(NaN, 0, 14);
          grips.fill(0, 14);
          for (const src of session.inputSources) {
            if (src.handedness !== 'left' && src.handedness !== 'right') continue;
            if (src.hand) {
              const buf = hands[src.handedness];
              if (readHand(frame, src.hand, ref, buf)) {
                if (src.handedness === 'left') left = buf; else right = buf;
              }
            } else if (readGrip(frame, src, ref, src.handedness === 'left' ? 0 : 1)) {
              anyGrip = true;
            }
          }
          app.xr_frame(t / 1000, head, left, right, anyGrip ? grips : none);
          const t1 = performance.now();
          renderXrLayer(app, frame, state, pose);
          keep(drawMs, performance.now() - t1);
          if (state.device && (lipsServo.left > 0 || lipsServo.right > 0)) {
            const s = app.status();
            for (const side of ['left', 'right']) if (lipsServo[side] > 0) servoLips(side, s);
          }
          keep(frameMs, performance.now() - t0);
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
 * Places iwer's session container (holding the page canvas during the
 * session) over the page's view area instead of the whole window, so the
 * panels stay visible and usable. No-op outside the emulator.
 */
function placeHeadsetView(state) {
  const box = state.device?.canvasContainer;
  if (!box) return;
  state.box = box;
  const area = document.getElementById('view') ?? document.body;
  const r = area.getBoundingClientRect();
  Object.assign(box.style, { left: `${r.left}px`, top: `${r.top}px`, width: `${r.width}px`, height: `${r.height}px`, zIndex: '5' });
}

/**
 * The in-headset render hook: the one place where the frame is drawn into
 * the XR layer. On the WebGL2 backend (`state.appGl`, the layer on the
 * app's context) every view of the viewer pose is drawn into the layer's
 * framebuffer (`App.render_xr_view` at `layer.getViewport(view)`, the
 * mirror or first-person mode; the first eye clears); when that
 * framebuffer is null (iwer, inline sessions) it is the page canvas's
 * default framebuffer, i.e. what iwer shows as the headset image. The
 * live solve already ran in `app.xr_frame`; `solve_xr_frame` is the
 * (cheap, while live) rest of the page's per-frame work without drawing
 * the canvas. Otherwise (WebGPU) the layer is cleared and the page canvas
 * draws the desktop mirror.
 */
export function renderXrLayer(app, frame, state, pose = frame.getViewerPose(state.ref)) {
  const { gl, layer } = state;
  if (state.appGl) {
    if (!pose) return;
    app.set_xr_viewer(pose.transform.matrix);
    app.solve_xr_frame();
    const fb = layer.framebuffer, w = layer.framebufferWidth, h = layer.framebufferHeight;
    pose.views.forEach((view, i) => {
      const vp = layer.getViewport(view);
      if (!vp || vp.width <= 0 || vp.height <= 0) return; // mono: iwer's zero-width right eye
      app.render_xr_view(fb, w, h, vp.x, vp.y, vp.width, vp.height, view.transform.inverse.matrix, view.projectionMatrix, i === 0);
    });
    state.layerViews = (state.layerViews ?? 0) + pose.views.length;
    return;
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
