//! The `#[wasm_bindgen]` layer: [`App`], a thin wrapper over
//! [`Session`](super::session::Session) and the canvas [`Gpu`]. Every method
//! turns a library error into a JS `Error` whose message is the error's text
//! (which names the file and the place).

use std::cell::RefCell;

use wasm_bindgen::prelude::*;

use super::demo;
use super::gpu::Gpu;
use super::session::Session;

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
            PANICS.with(|p| p.borrow_mut().push(format!("internal error (panic): {info}")));
            console_error_panic_hook::hook(info);
        }));
    });
}

fn js_err(e: crate::Error) -> JsError {
    JsError::new(&e.to_string())
}

fn now_ms() -> f64 {
    web_sys::window().and_then(|w| w.performance()).map_or(0.0, |p| p.now())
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
    /// Orbit camera: yaw and pitch (radians), distance (metres).
    yaw: f32,
    pitch: f32,
    distance_m: f32,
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
        session.set_avatar(demo::preset_avatar(demo::DEFAULT_AVATAR).map_err(js_err)?).map_err(js_err)?;
        session.set_take(demo::demo_take(demo::DEFAULT_TAKE).map_err(js_err)?).map_err(js_err)?;
        Ok(App { session, gpu, yaw: 0.0, pitch: 0.15, distance_m: 4.5 })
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
        let info = self.session.load_avatar_bytes(bytes, name).map_err(js_err)?;
        to_js(&info)
    }

    /// Uses a generated avatar preset (`man`, `woman`, `child`, `ogre`, `performer`).
    pub fn load_preset_avatar(&mut self, name: &str) -> Result<JsValue, JsError> {
        let info = demo::preset_avatar(name).and_then(|a| self.session.set_avatar(a)).map_err(js_err)?;
        to_js(&info)
    }

    /// Loads a take file (BVH, VRMA, or glTF / GLB / VRM with an animation).
    pub fn load_take(&mut self, bytes: &[u8], name: &str) -> Result<JsValue, JsError> {
        let info = self.session.load_take_bytes(bytes, name).map_err(js_err)?;
        to_js(&info)
    }

    /// Uses a built-in take (`arm-raise`).
    pub fn load_preset_take(&mut self, name: &str) -> Result<JsValue, JsError> {
        let info = demo::demo_take(name).and_then(|t| self.session.set_take(t)).map_err(js_err)?;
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

    /// Orbits the camera by `d_yaw`, `d_pitch` radians (pitch kept within ±85°).
    pub fn orbit(&mut self, d_yaw: f32, d_pitch: f32) {
        if d_yaw.is_finite() && d_pitch.is_finite() {
            self.yaw += d_yaw;
            self.pitch = (self.pitch + d_pitch).clamp(-1.48, 1.48);
        }
    }

    /// Multiplies the camera distance by `factor` (kept within 0.5–30 m).
    pub fn zoom(&mut self, factor: f32) {
        if factor.is_finite() && factor > 0.0 {
            self.distance_m = (self.distance_m * factor).clamp(0.5, 30.0);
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
        let result = self.gpu.frame(|_device, _queue, encoder, view| {
            // Background only, until the renderer (branch `render`) is merged.
            let _pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("background"),
                color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                    view,
                    depth_slice: None,
                    resolve_target: None,
                    ops: wgpu::Operations { load: wgpu::LoadOp::Clear(wgpu::Color { r: 0.09, g: 0.10, b: 0.12, a: 1.0 }), store: wgpu::StoreOp::Store },
                })],
                ..Default::default()
            });
        });
        result.map_err(|e| {
            self.session.push_error(e.clone());
            JsError::new(&e)
        })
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
