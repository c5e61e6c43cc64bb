//! The `#[wasm_bindgen]` layer: [`App`], a thin wrapper over
//! [`Session`](super::session::Session) and the canvas [`Gpu`]. Every method
//! turns a library error into a JS `Error` whose message is the error's text
//! (which names the file and the place).

use std::cell::RefCell;

use wasm_bindgen::prelude::*;

use glam::{Mat4, Vec3, Vec4};

#[path = "xr_render.rs"]
mod xr_render;

use super::demo;
use super::gpu::Gpu;
use super::overlays::add_body_overlays;
use super::session::metrics::target_name;
use super::session::Session;
use crate::render::{
    decode_image, AvatarGpuInput, AvatarId, Camera, Overlays, Renderer, Rgba8Image,
};

/// Colours of the overlays (linear RGBA): performer bones, contacts within
/// 1 cm, contacts farther, targets inside the body by more than 5 mm.
const BONE_RGBA: [f32; 4] = [0.95, 0.75, 0.2, 1.0];
const CONTACT_RGBA: [f32; 4] = [0.2, 1.0, 0.3, 1.0];
const NEAR_RGBA: [f32; 4] = [1.0, 0.85, 0.1, 1.0];
const PENETRATION_RGBA: [f32; 4] = [1.0, 0.15, 0.15, 1.0];

thread_local! {
    /// Panic messages caught by the hook, shown in `status().errors`.
    static PANICS: RefCell<Vec<String>> = const { RefCell::new(Vec::new()) };
}

/// Installs (once) a panic hook that logs to the console and records the
/// message for `status().errors`. Nothing is meant to panic: this is a net.
pub(super) fn install_panic_hook() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        std::panic::set_hook(Box::new(|info| {
            PANICS.with(|p| {
                p.borrow_mut()
                    .push(format!("internal error (panic): {info}"))
            });
            console_error_panic_hook::hook(info);
        }));
    });
}

fn js_err(e: crate::Error) -> JsError {
    JsError::new(&e.to_string())
}

fn now_ms() -> f64 {
    web_sys::window()
        .and_then(|w| w.performance())
        .map_or(0.0, |p| p.now())
}

/// What to add to `performance.now()` for milliseconds since the Unix epoch.
fn unix_from_clock_ms() -> f64 {
    web_sys::window()
        .and_then(|w| w.performance())
        .map_or(0.0, |p| p.time_origin())
}

fn to_js<T: serde::Serialize>(value: &T) -> Result<JsValue, JsError> {
    value
        .serialize(&serde_wasm_bindgen::Serializer::json_compatible())
        .map_err(|e| JsError::new(&format!("cannot convert to a JS value: {e}")))
}

/// The browser app: one canvas, a performer and the avatar views side by side.
#[wasm_bindgen]
pub struct App {
    session: Session,
    gpu: Gpu,
    renderer: Renderer,
    /// Renderer avatar per session view.
    view_ids: Vec<AvatarId>,
    /// Scene x offset per session view, and of the performer, metres.
    view_x_m: Vec<f32>,
    performer_x_m: f32,
    camera: Camera,
    overlays: Overlays,
    show_overlays: bool,
    /// Draw the body elements, targets and retro-projection vectors.
    show_elements: bool,
    segments: Vec<[Vec3; 2]>,
    /// The loaded avatar's base-colour images, decoded once per load
    /// (`None`: unused by any material or undecodable), uploaded to every view.
    textures: Vec<Option<Rgba8Image>>,
    /// The in-headset render path's state (`xr_render.rs`).
    xr: xr_render::XrState,
}

#[wasm_bindgen]
impl App {
    /// Creates the app on `canvas` (WebGPU if available, else WebGL2) with
    /// nothing loaded (the page loads the default avatar and take from
    /// `pkg/assets/`). Rejects with an `Error` when no graphics backend works.
    #[wasm_bindgen(js_name = new)]
    pub async fn create(canvas: web_sys::HtmlCanvasElement) -> Result<App, JsError> {
        App::create_on(canvas, false).await
    }
}

impl App {
    /// [`App::create`], on WebGL2 whatever the browser offers when `force_webgl2`.
    async fn create_on(
        canvas: web_sys::HtmlCanvasElement,
        force_webgl2: bool,
    ) -> Result<App, JsError> {
        install_panic_hook();
        let gpu = Gpu::new(canvas, force_webgl2)
            .await
            .map_err(|e| JsError::new(&e))?;
        let renderer = Renderer::new(&gpu.device, &gpu.queue, gpu.format());
        Ok(App {
            session: Session::new(),
            gpu,
            renderer,
            view_ids: Vec::new(),
            view_x_m: Vec::new(),
            performer_x_m: 0.0,
            camera: Camera::default(),
            overlays: Overlays::default(),
            show_overlays: true,
            show_elements: false,
            segments: Vec::new(),
            textures: Vec::new(),
            xr: Default::default(),
        })
    }
}

#[wasm_bindgen]
impl App {
    /// `"webgpu"` or `"webgl2"`.
    pub fn backend(&self) -> String {
        self.gpu.backend.name().into()
    }

    /// The built-in presets: `{ avatars: [...], takes: [...], methods: [...] }`
    /// (generated avatars and synthesised takes; the page adds the files of `pkg/assets/`).
    pub fn presets() -> Result<JsValue, JsError> {
        to_js(&serde_json::json!({
            "avatars": crate::generate::PRESETS,
            "takes": demo::DEMO_TAKES,
            "methods": super::session::Method::ALL.iter().map(|m| serde_json::json!({"name": m.name(), "available": true})).collect::<Vec<_>>(),
        }))
    }

    /// Loads an avatar file (glTF with embedded buffers, GLB, VRM) on an
    /// anthropometric body model; resolves to its info (with `sha256`, the
    /// calibration cache key). `name` (the file name) appears in errors.
    pub fn load_avatar(&mut self, bytes: &[u8], name: &str) -> Result<JsValue, JsError> {
        let mut info = self
            .session
            .load_avatar_bytes(bytes, name, None)
            .map_err(js_err)?;
        info.warnings.extend(self.decode_textures());
        self.sync_views().map_err(js_err)?;
        to_js(&info)
    }

    /// Uses a generated avatar preset (`man`, `woman`, `child`, `ogre`, `performer`).
    pub fn load_preset_avatar(&mut self, name: &str) -> Result<JsValue, JsError> {
        let mut info = self.session.load_preset_avatar(name).map_err(js_err)?;
        info.warnings.extend(self.decode_textures());
        self.sync_views().map_err(js_err)?;
        to_js(&info)
    }

    /// Fits the body surface to the loaded avatar's mesh and uses it; returns
    /// the calibration JSON (to cache by `sha256`).
    pub fn calibrate(&mut self) -> Result<String, JsError> {
        self.session.calibrate().map_err(js_err)
    }

    /// Uses a cached calibration JSON of the loaded avatar (checked against its file hash).
    pub fn apply_calibration(&mut self, json: &str) -> Result<(), JsError> {
        self.session.apply_calibration(json).map_err(js_err)
    }

    /// Loads a take file (BVH, VRMA, or glTF / GLB / VRM with an animation).
    pub fn load_take(&mut self, bytes: &[u8], name: &str) -> Result<JsValue, JsError> {
        let info = self.session.load_take_bytes(bytes, name).map_err(js_err)?;
        self.layout();
        to_js(&info)
    }

    /// Uses a built-in take (`arm-raise`).
    pub fn load_preset_take(&mut self, name: &str) -> Result<JsValue, JsError> {
        let info = demo::demo_take(name)
            .and_then(|t| self.session.set_take(t))
            .map_err(js_err)?;
        self.layout();
        to_js(&info)
    }

    /// Selects the method of the right-hand views (`egocentric`, `direct`, `scaled-ik`).
    pub fn set_method(&mut self, name: &str) -> Result<(), JsError> {
        self.session.set_method(name).map_err(js_err)
    }

    /// Selects how takes are solved: `live` (causal filters, the default)
    /// or `offline` (look-ahead over the whole take), the options the CLI
    /// and the evaluation use; the views and the export follow.
    pub fn set_solve_mode(&mut self, name: &str) -> Result<(), JsError> {
        self.session.set_solve_mode(name).map_err(js_err)
    }

    /// Shows `count` avatars (1..=16) solved with the selected method, with
    /// or without the direct view beside them.
    pub fn set_layout(&mut self, count: u32, direct_view: bool) -> Result<(), JsError> {
        self.session
            .set_layout(count as usize, direct_view)
            .map_err(js_err)?;
        self.sync_views().map_err(js_err)
    }

    /// Draws the overlays (performer bones, contact points) or not.
    pub fn set_overlays(&mut self, on: bool) {
        self.show_overlays = on;
    }

    /// Draws the coarse body elements of the direct and first selected view
    /// (translucent triangles, capsules, head sphere; green where a target
    /// touches within 1 cm, red where one is inside), all their targets and
    /// the egocentric retro-projection vectors — or not (default: off).
    pub fn set_element_overlays(&mut self, on: bool) {
        self.show_elements = on;
    }

    /// Moves to `frame` (0-based). Throws when out of range.
    pub fn seek(&mut self, frame: u32) -> Result<(), JsError> {
        self.session.seek(frame as usize).map_err(js_err)
    }

    /// Advances the playhead by `dt_s` seconds (looping; negative goes back).
    pub fn step(&mut self, dt_s: f64) -> Result<(), JsError> {
        self.session.step(dt_s).map_err(js_err)
    }

    /// Orbits the camera by a mouse drag of `dx_px`, `dy_px` pixels.
    pub fn orbit(&mut self, dx_px: f32, dy_px: f32) {
        if dx_px.is_finite() && dy_px.is_finite() {
            self.camera.orbit(dx_px, dy_px, 0.01);
        }
    }

    /// Pans the camera by a drag of `dx_px`, `dy_px` pixels.
    pub fn pan(&mut self, dx_px: f32, dy_px: f32) {
        if dx_px.is_finite() && dy_px.is_finite() {
            let h = self.gpu.config.height as f32;
            self.camera.pan(dx_px, dy_px, h);
        }
    }

    /// Zooms by `steps` wheel steps (positive: closer, ×1.1 per step).
    pub fn zoom(&mut self, steps: f32) {
        if steps.is_finite() {
            self.camera.zoom(steps);
        }
    }

    /// Frames every view again (the `F` key).
    pub fn reset_camera(&mut self) {
        self.camera = Camera::default();
        self.layout();
    }

    /// Resizes the drawing surface to `width × height` device pixels.
    pub fn resize(&mut self, width: u32, height: u32) {
        self.gpu.resize(width, height);
    }

    /// Solves the current frame and draws it. Errors are thrown and also kept
    /// in `status().errors`.
    pub fn frame(&mut self) -> Result<(), JsError> {
        if let Err(e) = self.session.solve(&now_ms) {
            self.session.push_error(e.to_string());
            return Err(js_err(e));
        }
        if let Err(e) = self.pose_views() {
            self.session.push_error(e.to_string());
            return Err(js_err(e));
        }
        self.build_overlays();
        self.renderer.set_overlays(&self.overlays);
        let (w, h) = (self.gpu.config.width, self.gpu.config.height);
        self.camera.aspect = w as f32 / h.max(1) as f32;
        let (renderer, camera) = (&mut self.renderer, &self.camera);
        let result = self
            .gpu
            .frame(|_device, _queue, encoder, view| renderer.render(encoder, view, w, h, camera));
        result.map_err(|e| {
            self.session.push_error(e.clone());
            JsError::new(&e)
        })
    }

    /// Plain JSON status: `backend`, `avatar`, `take`, `frame`, `frameCount`,
    /// `timeS`, `solvedFrames`, `method`, `methods`, `solveMicros`,
    /// `directSolveMicros`, `avatars`, `directView`, `contacts` (`target`,
    /// `element`, `distance_m`, `direct_distance_m`), `contactErrorM`,
    /// `penetrationM`, `errors`, `xr` (the live source: `active`, `frames`,
    /// `head`, `hands.left/right` with `tracked`, `input`, `weight` and the
    /// 25 `joints`, `calibration`, `performerFingers`, `avatarFingers`,
    /// `performerPoints`; see `Session::status`).
    pub fn status(&self) -> Result<JsValue, JsError> {
        let mut s = self.session.status(self.gpu.backend.name());
        PANICS.with(|p| s.errors.extend(p.borrow().iter().cloned()));
        to_js(&s)
    }

    /// Solves the crowd (views after the first selected one) in the page's
    /// worker (`true`) or here in `frame()` (`false`, the default); see
    /// `crowd_plan`, `crowd_input`, `set_crowd_skins`.
    pub fn set_worker(&mut self, on: bool) {
        self.session.set_offload(on);
    }

    /// Views the worker solves (0 when it is off or the crowd is one avatar).
    pub fn offloaded_views(&self) -> u32 {
        self.session.offloaded_views() as u32
    }

    /// Changes whenever the crowd's plan changes (send `crowd_plan()` again).
    pub fn crowd_generation(&self) -> f64 {
        self.session.crowd_generation() as f64
    }

    /// The crowd's set-up for the worker (JSON), or `undefined` when nothing is offloaded.
    pub fn crowd_plan(&self) -> Option<String> {
        self.session.crowd_plan_json()
    }

    /// The performer frame of the last `frame()` for the worker (a
    /// `Float64Array`: generation, sequence, time, tracking, root, joints,
    /// rotations); empty when nothing is offloaded.
    pub fn crowd_input(&self) -> Vec<f64> {
        let mut out = Vec::new();
        self.session.crowd_input(&mut out);
        out
    }

    /// Uses the worker's skinning matrices for the crowd from the next
    /// `frame()`; `false` when they belong to an older plan (dropped).
    /// Throws when the length does not fit.
    pub fn set_crowd_skins(&mut self, generation: f64, skins: &[f32]) -> Result<bool, JsError> {
        self.session
            .set_crowd_skins(generation as u64, skins)
            .map_err(js_err)
    }

    /// Frames solved since start (`status().solvedFrames`, without building the status).
    pub fn solved_frames(&self) -> f64 {
        self.session.status_solved_frames() as f64
    }

    /// View `k`'s skinning matrices as drawn (column-major 4×4 per joint;
    /// empty out of range): for tests comparing the worker's crowd with the
    /// main thread's.
    pub fn view_skin(&self, k: u32) -> Vec<f32> {
        self.session
            .skin_matrices(k as usize)
            .iter()
            .flat_map(|m| m.to_cols_array())
            .collect()
    }

    /// Where view `k` stands on screen: `[x, y]` canvas pixels (origin top
    /// left) of the point at its place on the floor row, at 60 % of the
    /// avatar's mesh height (the chest); `[NaN, NaN]` out of range or hidden.
    pub fn view_screen(&self, k: u32) -> Vec<f32> {
        let k = k as usize;
        if !self.session.view_visible(k) {
            return vec![f32::NAN, f32::NAN];
        }
        let top = self.session.avatar().map_or(1.8, |a| {
            a.meshes
                .iter()
                .flat_map(|m| &m.positions)
                .fold(f32::MIN, |h, p| h.max(p.y))
        });
        self.to_screen(Vec3::new(self.view_x(k), 0.6 * top, 0.0))
            .to_vec()
    }

    /// Per take frame, the last solve time of the selected method in
    /// microseconds (NaN: not solved yet).
    pub fn solve_times(&self) -> Vec<f32> {
        self.session.series("solve").to_vec()
    }

    /// A per-frame series over the take (see `Session::series`): `solve`
    /// (µs), `contact`, `penetration` (m), and `direct-…` for the direct view.
    pub fn series(&self, name: &str) -> Vec<f32> {
        self.session.series(name).to_vec()
    }

    /// Mean solve time per frame of `method` over `passes` passes of the
    /// take, microseconds (a fresh solver, timed with `performance.now`).
    pub fn time_method(&self, method: &str, passes: u32) -> Result<f64, JsError> {
        let m = method.parse().map_err(js_err)?;
        self.session
            .time_method(m, passes as usize, &now_ms)
            .map_err(js_err)
    }

    /// Where the performer's contacts of the current frame are on screen:
    /// `[{ target, selected: [x, y], direct: [x, y] }]` in canvas pixels
    /// (origin top left) for the first selected view and the direct view,
    /// the same target on both avatars. Empty before a solve.
    pub fn contact_probe(&self) -> Result<JsValue, JsError> {
        let bits = self.session.performer_contact_bits();
        let mut out = Vec::new();
        let (Some((sel, _)), Some((dir, _))) =
            (self.session.view_targets(1), self.session.view_targets(0))
        else {
            return to_js(&out);
        };
        let (sx, dx) = (self.view_x(1), self.view_x(0));
        for j in 0..sel.len() {
            if bits >> j & 1 == 1 {
                out.push(serde_json::json!({
                    "target": target_name(j),
                    "selected": self.to_screen(sel[j] + Vec3::X * sx),
                    "direct": self.to_screen(dir[j] + Vec3::X * dx),
                }));
            }
        }
        to_js(&out)
    }

    /// Starts the live (WebXR) source: from now on `xr_frame` drives the
    /// performer instead of the take (see `Session::xr_begin`).
    pub fn xr_begin(&mut self) -> Result<(), JsError> {
        self.session.xr_begin().map_err(js_err)?;
        self.layout();
        Ok(())
    }

    /// Ends the live source; the take plays again.
    pub fn xr_end(&mut self) {
        self.session.xr_end();
        self.layout();
    }

    /// Whether the live source is active.
    pub fn xr_active(&self) -> bool {
        self.session.xr_active()
    }

    /// One XR frame in flat typed arrays (no per-joint objects): `time_s`
    /// seconds; `head` 7 floats (position m, quaternion x y z w; all NaN
    /// when the viewer pose is null); `left`, `right` 200 floats (25 joints ×
    /// position, quaternion, radius; empty when the hand is not tracked);
    /// `grips` empty or 14 floats (left, right; NaN position when absent).
    /// Estimates the performer, feeds a running calibration and solves
    /// every view (draw with `frame()`). Throws an `Error` for wrong
    /// lengths or without `xr_begin`; NaN joints only mark that hand
    /// rejected (`status().xr.hands.left.input`).
    pub fn xr_frame(
        &mut self,
        time_s: f64,
        head: &[f32],
        left: &[f32],
        right: &[f32],
        grips: &[f32],
    ) -> Result<(), JsError> {
        self.session
            .xr_frame(time_s, head, left, right, grips, &now_ms)
            .map_err(|e| {
                self.session.push_error(e.to_string());
                js_err(e)
            })
    }

    /// Starts the guided performer calibration (needs `xr_begin`).
    pub fn xr_calibration_start(&mut self) -> Result<(), JsError> {
        self.session.xr_calibration_start().map_err(js_err)
    }

    /// The running calibration: `{ step, index, count, instruction,
    /// progress, holding, need, done }`, or `null` when none runs.
    pub fn xr_calibration_status(&self) -> Result<JsValue, JsError> {
        to_js(&self.session.status("").xr.calibration)
    }

    /// Skips the current calibration step.
    pub fn xr_calibration_skip(&mut self) -> Result<(), JsError> {
        self.session.xr_calibration_skip().map_err(js_err)
    }

    /// Stops the running calibration without using it.
    pub fn xr_calibration_cancel(&mut self) {
        self.session.xr_calibration_cancel();
    }

    /// Uses the finished calibration for the live performer; returns its
    /// JSON (to store in IndexedDB). Throws while a step is still open.
    pub fn xr_calibration_accept(&mut self) -> Result<String, JsError> {
        self.session.xr_calibration_accept().map_err(js_err)
    }

    /// Uses a stored performer calibration JSON (from `xr_calibration_accept`).
    pub fn set_performer_calibration(&mut self, json: &str) -> Result<(), JsError> {
        self.session.set_performer_calibration(json).map_err(js_err)
    }

    /// The live performer's calibration as the shared versioned calibration
    /// document (the avatars' format), for download.
    pub fn performer_calibration_document(&self) -> Result<String, JsError> {
        self.session
            .performer_calibration_document()
            .map_err(js_err)
    }

    /// Live solve times per frame (encoding + first selected view), microseconds.
    pub fn xr_solve_times(&self) -> Vec<f32> {
        self.session.series("xr-solve").to_vec()
    }

    /// The retargeted take as a file: `bvh`, `glb` or `vrma`.
    pub fn export(&self, format: &str) -> Result<Vec<u8>, JsError> {
        self.session.export(format).map_err(js_err)
    }

    /// Performer: the hello frame (a `Uint8Array`) to send first on each
    /// new connection: the take's performer skeleton and calibration and
    /// the stream epoch (the stream clock starts at the first call).
    /// Throws without a take.
    pub fn remote_hello(&mut self) -> Result<Vec<u8>, JsError> {
        self.session
            .remote_hello(now_ms(), unix_from_clock_ms())
            .map_err(js_err)
    }

    /// Performer: the wire frame (a `Uint8Array`) of the last solved
    /// performer pose, stamped now. Throws before `remote_hello`.
    pub fn remote_frame(&mut self) -> Result<Vec<u8>, JsError> {
        self.session.remote_frame(now_ms()).map_err(js_err)
    }

    /// Viewer: takes one received binary message that arrived at
    /// `arrival_ms` (`performance.now()`): a performer hello (the viewer's
    /// performer becomes the stream's) or a performer frame (into the
    /// jitter buffer). Throws an `Error` on a malformed frame (counted in
    /// `remote_status().malformed`; keep going).
    pub fn remote_receive(&mut self, bytes: &[u8], arrival_ms: f64) -> Result<(), JsError> {
        let hellos = self.session.remote_status().hellos;
        let r = self
            .session
            .remote_receive(bytes, arrival_ms, unix_from_clock_ms())
            .map_err(js_err);
        if self.session.remote_status().hellos != hellos {
            self.layout();
        }
        r
    }

    /// The remote counters: `{ role, framesSent, framesReceived, malformed,
    /// beforeHello, hellos, performer, latencyMs, playout
    /// ('empty'|'buffering'|'live'|'stalled'), jitter: { accepted,
    /// reordered, duplicate, late, overflow, buffered, delayMs, jitterMs,
    /// intervalMs } }`.
    pub fn remote_status(&self) -> Result<JsValue, JsError> {
        to_js(&self.session.remote_status())
    }

    /// Viewer: `{ timeS, rotations }` of the performer pose the last frame
    /// solved (stream time, seconds; `x, y, z, w` per joint), or `null`
    /// before the first played-out frame.
    pub fn remote_pose(&self) -> Result<JsValue, JsError> {
        match self.session.remote_pose() {
            None => Ok(JsValue::NULL),
            Some((t, pose)) => to_js(&serde_json::json!({
                "timeS": t,
                "rotations": pose.local_rotations.iter().flat_map(|q| q.to_array()).collect::<Vec<f32>>(),
            })),
        }
    }

    /// Performer: the rotations (`x, y, z, w` per joint) it sent at stream
    /// time `time_s`, interpolated as a viewer does, or `undefined` outside
    /// the last 512 frames.
    pub fn remote_sent_pose(&self, time_s: f64) -> Option<Vec<f32>> {
        self.session.remote_sent_pose(time_s).map(|p| {
            p.local_rotations
                .iter()
                .flat_map(|q| q.to_array())
                .collect()
        })
    }
}

/// WebHID trackers and VMC out (`www/hid.js`, `www/vmc.js`; pure side in
/// `session::hid` and `session::vmc`).
#[wasm_bindgen]
impl App {
    /// The `navigator.hid.requestDevice` filters of every device a decoder
    /// exists for (JSON array text, e.g. `[{"vendorId":1356,"productId":1476},…]`).
    pub fn hid_filters() -> String {
        crate::web::session::hid::hid_filters_json()
    }

    /// Decodes one `inputreport` of tracker `device` (the page's key for
    /// it; USB ids `vendor_id:product_id`; `data` without the report id):
    /// `{ device, orientation: [x,y,z,w], positionM, timeS, buttons, battery }`.
    /// Throws (counted in `hid_status().errors`) on a report the decoder
    /// refuses or a device it does not know.
    pub fn hid_report(
        &mut self,
        device: &str,
        vendor_id: u16,
        product_id: u16,
        report_id: u8,
        data: &[u8],
    ) -> Result<JsValue, JsError> {
        let r = self
            .session
            .hid_report(device, vendor_id, product_id, report_id, data)
            .map_err(js_err)?;
        to_js(&r)
    }

    /// Assigns tracker `device` to the VRM 1.0 bone `bone` (`"head"`,
    /// `"leftLowerArm"`…); from the next solve it sets that bone.
    pub fn hid_assign(&mut self, device: &str, bone: &str) -> Result<(), JsError> {
        self.session.hid_assign(device, bone).map_err(js_err)
    }

    /// Removes `device`'s assignment; whether it had one.
    pub fn hid_unassign(&mut self, device: &str) -> bool {
        self.session.hid_unassign(device)
    }

    /// Takes `device`'s current reading as its bone's T-pose (the mounting).
    pub fn hid_calibrate(&mut self, device: &str) -> Result<(), JsError> {
        self.session.hid_calibrate(device).map_err(js_err)
    }

    /// `{ devices: [{ device, reports, errors, orientation, bone, lastError }],
    /// errors, lastError, appliedFrames }`.
    pub fn hid_status(&self) -> Result<JsValue, JsError> {
        to_js(&self.session.hid_status())
    }

    /// The retargeted avatar on the canonical humanoid: `{ time_s,
    /// hips_position_m, rotations: { vrmBone: [x,y,z,w] }, world_rotations }`
    /// (the body of `POST /vmc/pose`). Throws without an avatar.
    pub fn vmc_avatar_pose(&self) -> Result<JsValue, JsError> {
        to_js(&self.session.vmc_avatar_pose().map_err(js_err)?)
    }
}

impl App {
    /// Replaces the renderer's avatars by one per session view and lays them out.
    fn sync_views(&mut self) -> crate::Result<()> {
        for id in self.view_ids.drain(..) {
            self.renderer.remove_avatar(id)?;
        }
        if let Some(avatar) = self.session.avatar() {
            let input = AvatarGpuInput::from_avatar(avatar)?;
            for k in 0..self.session.view_count() {
                let id = self.renderer.add_avatar(&input);
                self.renderer
                    .set_avatar_visible(id, self.session.view_visible(k))?;
                for (i, img) in self.textures.iter().enumerate() {
                    if let Some(img) = img {
                        self.renderer.set_texture_rgba(
                            id,
                            i,
                            img.width,
                            img.height,
                            &img.pixels,
                        )?;
                    }
                }
                self.view_ids.push(id);
            }
        }
        self.layout();
        Ok(())
    }

    /// Decodes the loaded avatar's base-colour images that a material uses
    /// (PNG, JPEG) into `self.textures`; returns one warning text per image
    /// that does not decode (drawn white).
    fn decode_textures(&mut self) -> Vec<String> {
        self.textures.clear();
        let mut warnings = Vec::new();
        let Some(avatar) = self.session.avatar() else {
            return warnings;
        };
        let used: Vec<bool> = (0..avatar.images.len())
            .map(|i| {
                avatar
                    .materials
                    .iter()
                    .any(|m| m.base_color_image == Some(i))
            })
            .collect();
        for (i, image) in avatar.images.iter().enumerate() {
            if !used[i] {
                self.textures.push(None);
                continue;
            }
            let context = format!("avatar image {i}");
            match decode_image(image, &context) {
                Ok(img) => self.textures.push(Some(img)),
                Err(e) => {
                    warnings.push(format!("{e}; drawn untextured"));
                    self.textures.push(None);
                }
            }
        }
        warnings
    }

    fn view_x(&self, k: usize) -> f32 {
        self.view_x_m.get(k).copied().unwrap_or(0.0)
    }

    /// Places the performer and the shown views in a row along +X, centred,
    /// one avatar width and a bit apart, and frames them.
    fn layout(&mut self) {
        let (mut lo, mut hi) = (Vec3::splat(f32::MAX), Vec3::splat(f32::MIN));
        if let Some(a) = self.session.avatar() {
            for m in &a.meshes {
                for p in &m.positions {
                    lo = lo.min(*p);
                    hi = hi.max(*p);
                }
            }
        }
        let (width, height) = if lo.x <= hi.x {
            (hi.x - lo.x, hi.y.max(0.5))
        } else {
            (0.8, 1.8)
        };
        let spacing = (width * 1.25).max(0.9);
        let n = self.session.view_count();
        let shown: Vec<usize> = (0..n).filter(|&k| self.session.view_visible(k)).collect();
        let slots = shown.len() + 1;
        let x0 = -0.5 * spacing * (slots - 1) as f32;
        self.performer_x_m = x0;
        self.view_x_m = vec![0.0; n];
        for (slot, &k) in shown.iter().enumerate() {
            self.view_x_m[k] = x0 + spacing * (slot + 1) as f32;
        }
        let (w, h) = (self.gpu.config.width, self.gpu.config.height);
        self.camera.aspect = w as f32 / h.max(1) as f32;
        self.camera.frame_bounds(
            Vec3::new(x0 - 0.5 * spacing, 0.0, -0.3),
            Vec3::new(-x0 + 0.5 * spacing, height, 0.3),
        );
    }

    fn pose_views(&mut self) -> crate::Result<()> {
        for (k, &id) in self.view_ids.iter().enumerate() {
            if !self.session.view_visible(k) {
                continue;
            }
            let model = Mat4::from_translation(Vec3::X * self.view_x(k));
            self.renderer
                .set_avatar_pose(id, model, self.session.skin_matrices(k))?;
        }
        Ok(())
    }

    fn build_overlays(&mut self) {
        self.overlays.clear();
        if self.show_elements {
            for k in [0, 1] {
                if !self.session.view_visible(k) {
                    continue;
                }
                let (Some(posed), Some(d)) =
                    (self.session.view_posed(k), self.session.view_distances(k))
                else {
                    continue;
                };
                let shift = Vec3::X * self.view_x(k);
                add_body_overlays(
                    &mut self.overlays,
                    posed,
                    d,
                    self.session.view_retargeted(k),
                    shift,
                );
            }
        }
        if !self.show_overlays {
            return;
        }
        self.session.performer_segments(&mut self.segments);
        let shift = Vec3::X * self.performer_x_m;
        for [a, b] in &self.segments {
            self.overlays
                .lines
                .push((*a + shift, *b + shift, BONE_RGBA));
        }
        let bits = self.session.performer_contact_bits();
        for k in [0, 1] {
            if !self.session.view_visible(k) {
                continue;
            }
            let Some((targets, distances)) = self.session.view_targets(k) else {
                continue;
            };
            let shift = Vec3::X * self.view_x(k);
            for (j, (p, d)) in targets.iter().zip(distances).enumerate() {
                if bits >> j & 1 == 0 {
                    continue;
                }
                let rgba = if *d < -0.005 {
                    PENETRATION_RGBA
                } else if d.abs() <= 0.01 {
                    CONTACT_RGBA
                } else {
                    NEAR_RGBA
                };
                self.overlays.points.push((*p + shift, 0.02, rgba));
            }
        }
    }

    /// Canvas pixel (origin top left) of world point `p`; `[NaN, NaN]` behind the eye.
    fn to_screen(&self, p: Vec3) -> [f32; 2] {
        let (w, h) = (self.gpu.config.width as f32, self.gpu.config.height as f32);
        let clip = self.camera.view_proj() * Vec4::new(p.x, p.y, p.z, 1.0);
        if clip.w <= 0.0 {
            return [f32::NAN, f32::NAN];
        }
        let ndc = clip.truncate() / clip.w;
        [(ndc.x * 0.5 + 0.5) * w, (0.5 - ndc.y * 0.5) * h]
    }
}
