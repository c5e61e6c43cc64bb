//! The `#[wasm_bindgen]` class the page's solve worker (`www/solve-worker.js`)
//! hosts: [`CrowdWorker`], a thin wrapper over
//! [`Crowd`](super::session::crowd::Crowd) (see
//! [`crowd`](super::session::crowd) for the split and the protocol). It lives
//! in the page's own wasm module, so the worker runs exactly the main
//! thread's solver code; it needs no canvas, no window and no GPU.

use wasm_bindgen::prelude::*;

use super::session::crowd::Crowd;

#[wasm_bindgen]
extern "C" {
    /// `performance.now()` of the current global (a window or a worker), ms.
    #[wasm_bindgen(js_namespace = performance, js_name = now)]
    fn performance_now() -> f64;
}

fn no_crowd() -> JsError {
    JsError::new("crowd worker: no plan yet (send a plan first)")
}

/// The crowd views of the page, solved in a Web Worker.
#[wasm_bindgen]
pub struct CrowdWorker {
    crowd: Option<Crowd>,
}

impl Default for CrowdWorker {
    fn default() -> Self {
        Self::new()
    }
}

#[wasm_bindgen]
impl CrowdWorker {
    /// A worker with no plan.
    #[wasm_bindgen(constructor)]
    pub fn new() -> CrowdWorker {
        super::app::install_panic_hook();
        CrowdWorker { crowd: None }
    }

    /// Uses a plan (`App.crowd_plan()` JSON). On error the previous plan stays.
    pub fn set_plan(&mut self, json: &str) -> Result<(), JsError> {
        let crowd = Crowd::from_plan_json(json).map_err(|e| JsError::new(&e.to_string()))?;
        self.crowd = Some(crowd);
        Ok(())
    }

    /// The plan's generation (−1 without one).
    pub fn generation(&self) -> f64 {
        self.crowd.as_ref().map_or(-1.0, |c| c.generation() as f64)
    }

    /// Crowd views of the plan (0 without one).
    pub fn views(&self) -> u32 {
        self.crowd.as_ref().map_or(0, |c| c.views() as u32)
    }

    /// Solves one `App.crowd_input()` array on every view; returns the
    /// encoding time in microseconds. Throws for another generation, a
    /// malformed array, or without a plan.
    pub fn solve(&mut self, input: &[f64]) -> Result<f64, JsError> {
        let crowd = self.crowd.as_mut().ok_or_else(no_crowd)?;
        crowd
            .solve(input, &performance_now)
            .map_err(|e| JsError::new(&e.to_string()))
    }

    /// The skinning matrices of the last solve (a fresh `Float32Array`,
    /// transferable): view-major, a column-major 4×4 per avatar joint.
    pub fn skins(&self) -> Vec<f32> {
        self.crowd
            .as_ref()
            .map_or(Vec::new(), |c| c.skins().to_vec())
    }

    /// Per view, the last solve + skinning time, microseconds.
    pub fn micros(&self) -> Vec<f32> {
        self.crowd
            .as_ref()
            .map_or(Vec::new(), |c| c.micros().to_vec())
    }
}
