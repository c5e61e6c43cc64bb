//! The `#[wasm_bindgen]` layer: [`App`], a thin wrapper over
//! [`Session`](super::session::Session) and the canvas [`Gpu`]. Every method
//! turns a library error into a JS `Error` whose message is the error's text
//! (which names the file and the place).

use std::cell::RefCell;

use wasm_bindgen::prelude::*;

use glam::{Mat4, Vec3};

use super::demo;
use super::gpu::Gpu;
use super::session::Session;
use crate::render::{AvatarGpuInput, AvatarId, Camera, Overlays, Renderer};

/// Side-by-side layout: the performer (skeleton lines) at −X, the avatar at +X, metres.
const PERFORMER_OFFSET_X_M: f32 = -0.6;
const AVATAR_OFFSET_X_M: f32 = 0.6;

thread_local! {
    /// Panic messages caught by the hook, shown in `status().errors`.
    static PANICS: RefCell<Vec<String>> = const { RefCell::new(Vec::new()) };
}

/// Installs (once) a panic hook that logs to the console and records the
/// message for `status().errors`. Nothing is meant to panic: this is a net.
fn install_panic_hook() {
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

fn to_js<T: serde::Serialize>(value: &T) -> Result<JsValue, JsError> {
    value
        .serialize(&serde_wasm_bindgen::Serializer::json_compatible())
        .map_err(|e| JsError::new(&format!("cannot convert to a JS value: {e}")))
}

/// The browser app: one canvas, one avatar, one take.
#[wasm_bindgen]
pub struct App {
    session: Session,
    gpu: Gpu,
    renderer: Renderer,
    avatar_id: Option<AvatarId>,
    camera: Camera,
    overlays: Overlays,
    segments: Vec<[Vec3; 2]>,
}

#[wasm_bindgen]
impl App {
    /// Creates the app on `canvas` (WebGPU if available, else WebGL2) with the
    /// default avatar (generated ogre) and take (synthesised arm raise).
    /// Resolves to the app; rejects with an `Error` when no graphics backend works.
    #[wasm_bindgen(js_name = new)]
    pub async fn create(canvas: web_sys::HtmlCanvasElement) -> Result<App, JsError> {
        install_panic_hook();
        let gpu = Gpu::new(canvas).await.map_err(|e| JsError::new(&e))?;
        let mut session = Session::new();
        session
            .set_avatar(demo::preset_avatar(demo::DEFAULT_AVATAR).map_err(js_err)?)
            .map_err(js_err)?;
        session
            .set_take(demo::demo_take(demo::DEFAULT_TAKE).map_err(js_err)?)
            .map_err(js_err)?;
        let renderer = Renderer::new(&gpu.device, &gpu.queue, gpu.format());
        let mut app = App {
            session,
            gpu,
            renderer,
            avatar_id: None,
            camera: Camera::default(),
            overlays: Overlays::default(),
            segments: Vec::new(),
        };
        app.upload_avatar().map_err(js_err)?;
        app.camera.distance = 4.5;
        app.camera.target = Vec3::new(0.0, 0.9, 0.0);
        Ok(app)
    }

    /// `"webgpu"` or `"webgl2"`.
    pub fn backend(&self) -> String {
        self.gpu.backend.name().into()
    }

    /// The built-in presets: `{ avatars: [...], takes: [...], methods: [...] }`.
    pub fn presets() -> Result<JsValue, JsError> {
        to_js(&serde_json::json!({
            "avatars": crate::generate::PRESETS,
            "takes": demo::DEMO_TAKES,
            "methods": super::session::Method::ALL.iter().map(|m| serde_json::json!({"name": m.name(), "available": m.available()})).collect::<Vec<_>>(),
        }))
    }

    /// Loads an avatar file (glTF with embedded buffers, GLB, VRM); resolves to
    /// its info. `name` (the file name) appears in errors.
    pub fn load_avatar(&mut self, bytes: &[u8], name: &str) -> Result<JsValue, JsError> {
        let info = self
            .session
            .load_avatar_bytes(bytes, name)
            .map_err(js_err)?;
        self.upload_avatar().map_err(js_err)?;
        to_js(&info)
    }

    /// Uses a generated avatar preset (`man`, `woman`, `child`, `ogre`, `performer`).
    pub fn load_preset_avatar(&mut self, name: &str) -> Result<JsValue, JsError> {
        let info = demo::preset_avatar(name)
            .and_then(|a| self.session.set_avatar(a))
            .map_err(js_err)?;
        self.upload_avatar().map_err(js_err)?;
        to_js(&info)
    }

    /// Loads a take file (BVH, VRMA, or glTF / GLB / VRM with an animation).
    pub fn load_take(&mut self, bytes: &[u8], name: &str) -> Result<JsValue, JsError> {
        let info = self.session.load_take_bytes(bytes, name).map_err(js_err)?;
        to_js(&info)
    }

    /// Uses a built-in take (`arm-raise`).
    pub fn load_preset_take(&mut self, name: &str) -> Result<JsValue, JsError> {
        let info = demo::demo_take(name)
            .and_then(|t| self.session.set_take(t))
            .map_err(js_err)?;
        to_js(&info)
    }

    /// Selects the retargeting method (`direct`; `scaled-ik` and
    /// `egocentric` throw "not available yet" until the solver lands).
    pub fn set_method(&mut self, name: &str) -> Result<(), JsError> {
        self.session.set_method(name).map_err(js_err)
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

    /// Zooms by `steps` wheel steps (positive: closer, ×1.1 per step).
    pub fn zoom(&mut self, steps: f32) {
        if steps.is_finite() {
            self.camera.zoom(steps);
        }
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
        if let Some(id) = self.avatar_id {
            let model = Mat4::from_translation(Vec3::new(AVATAR_OFFSET_X_M, 0.0, 0.0));
            if let Err(e) = self
                .renderer
                .set_avatar_pose(id, model, self.session.skin_matrices())
            {
                self.session.push_error(e.to_string());
                return Err(js_err(e));
            }
        }
        self.session.performer_segments(&mut self.segments);
        self.overlays.clear();
        let shift = Vec3::new(PERFORMER_OFFSET_X_M, 0.0, 0.0);
        for [a, b] in &self.segments {
            self.overlays
                .lines
                .push((*a + shift, *b + shift, [0.95, 0.75, 0.2, 1.0]));
        }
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

    /// Uploads the session's avatar to the renderer, replacing the previous one.
    fn upload_avatar(&mut self) -> crate::Result<()> {
        if let Some(id) = self.avatar_id.take() {
            self.renderer.remove_avatar(id)?;
        }
        if let Some(avatar) = self.session.avatar() {
            self.avatar_id = Some(
                self.renderer
                    .add_avatar(&AvatarGpuInput::from_avatar(avatar)?),
            );
        }
        Ok(())
    }

    /// Plain JSON status: `backend`, `avatar`, `take`, `frame`, `frameCount`,
    /// `timeS`, `solvedFrames`, `method`, `methods`, `solveMicros`,
    /// `contacts`, `errors`.
    pub fn status(&self) -> Result<JsValue, JsError> {
        let mut s = self.session.status(self.gpu.backend.name());
        PANICS.with(|p| s.errors.extend(p.borrow().iter().cloned()));
        to_js(&s)
    }

    /// Per take frame, the last solve time in microseconds (NaN: not solved yet).
    pub fn solve_times(&self) -> Vec<f32> {
        self.session.solve_times_micros().to_vec()
    }

    /// The retargeted take as a file: `bvh`, `glb` or `vrma`.
    pub fn export(&self, format: &str) -> Result<Vec<u8>, JsError> {
        self.session.export(format).map_err(js_err)
    }
}
