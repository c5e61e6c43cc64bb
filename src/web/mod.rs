//! The browser app's Rust side.
//!
//! - [`session`]: the page's state and operations in pure Rust (load, method,
//!   playhead, solve, status, export); tested natively.
//! - [`demo`]: built-in content (generated avatars, a synthesised take) so the
//!   page works from the repository alone.
//! - [`overlays`] (feature `render`): the coarse surface elements, targets,
//!   retro-projection vectors and contacts of a view as plain overlays.
//! - `app` / `gpu` (only with feature `web` on `wasm32`): the thin
//!   `#[wasm_bindgen]` layer (`App`) and the wgpu surface on the canvas;
//!   `worker`: the class the page's solve worker hosts (`CrowdWorker`). Every
//!   `cfg(target_arch = "wasm32")` of the crate lives in this module.

pub mod demo;
#[cfg(feature = "render")]
pub mod overlays;
pub mod session;

#[cfg(all(feature = "web", target_arch = "wasm32"))]
mod app;
#[cfg(all(feature = "web", target_arch = "wasm32"))]
mod gpu;
#[cfg(all(feature = "web", target_arch = "wasm32"))]
mod worker;
