//! The in-headset render path: [`App`] draws the retargeted avatar into a
//! WebGL2 framebuffer it is handed — the `XRWebGLLayer`'s framebuffer of a
//! WebXR session — one eye (viewport) per call.
//!
//! **Why WebGL2 and wgpu-hal:** wgpu has no WebXR API, and WebXR layers
//! (`XRWebGLLayer`; IWER, the emulator the tests use, implements nothing
//! else) are WebGL-only: a WebGPU device cannot draw into them. So the XR
//! path runs on wgpu's GL backend and wraps the layer's `WebGLFramebuffer`
//! as a wgpu texture through wgpu-hal 30's gles backend:
//! `hal::gles::Texture { inner: TextureInner::ExternalFramebuffer { inner:
//! framebuffer }, .. }` (the fields are public; wgpu-hal 30 has no
//! constructor for it on the web, `texture_from_raw` is native only), then
//! `Device::create_texture_from_hal::<hal::api::Gles>`. A render pass on a
//! view of that texture makes wgpu-hal bind the external framebuffer
//! instead of its own (`bind_external_framebuffer`); our depth texture is
//! attached to it as well. The renderer then draws with
//! [`Renderer::render_view_bottom_up_as`], because wgpu's GL backend stores
//! images top row first and an external framebuffer is read bottom row
//! first by the compositor.
//!
//! **The WebGL context** must be the one wgpu made on the page canvas: JS
//! gets it with [`App::webgl_context`] (or `canvas.getContext('webgl2')`,
//! which returns the same object), calls `await gl.makeXRCompatible()`, and
//! makes `new XRWebGLLayer(session, gl)` from it. On the WebGPU backend the
//! XR calls throw (`?backend=webgl2` makes the page pick WebGL2).
//!
//! **Per frame** (xr.js): `app.solve_xr_frame()` (the solve without the
//! canvas draw), `app.set_xr_viewer(pose.transform.matrix)`, then
//! for each `view` of `pose.views`, with `vp = layer.getViewport(view)`:
//! `app.render_xr_view(layer.framebuffer, layer.framebufferWidth,
//! layer.framebufferHeight, vp.x, vp.y, vp.width, vp.height,
//! view.transform.inverse.matrix, view.projectionMatrix, i === 0)`.
//! `framebuffer` may be `null` (IWER, or an inline session): then wgpu-hal
//! draws into the canvas's default framebuffer.
//!
//! **What is drawn:** the first selected view's avatar (the method's
//! result; the direct view when it is the only one), placed by the mode
//! ([`App::set_xr_mode`]): `mirror` (reflected through the virtual mirror,
//! see [`crate::geometry::first_person::mirror_reflection`]; the light is
//! reflected with it, so the image is that of a real mirror), `first-person`
//! (the avatar's eye point at the user's eyes, the head hidden as the VRM
//! `firstPerson` annotations say) or `world` (as solved). The page's other
//! avatars and overlays are not drawn in the headset.

use glam::{Affine3A, Mat4, Vec3};
use wasm_bindgen::prelude::*;

use super::{js_err, now_ms, App};
use crate::geometry::first_person::{
    eye_point, first_person_placement, mirror_reflection, view_avatar, MIRROR_DISTANCE_M,
};
use crate::render::{wgpu, AvatarGpuInput, AvatarId, Overlays, RenderTarget, View};
use crate::skeleton::{map_humanoid, HumanBone};

/// The colour format the wrapped framebuffer is declared with: WebGL2
/// framebuffers (the canvas's, an XR layer's, an `RGBA8` texture's) hold
/// 8-bit values that are displayed as sRGB without the GL encoding them,
/// so the renderer's shaders encode (what it does for non-sRGB formats).
const XR_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;

// GL enums of that format (glow's values), for wgpu-hal's format description.
const GL_RGBA8: u32 = 0x8058;
const GL_RGBA: u32 = 0x1908;
const GL_UNSIGNED_BYTE: u32 = 0x1401;

/// How the avatar is placed in the headset.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum XrMode {
    /// In the virtual mirror, [`MIRROR_DISTANCE_M`] ahead, facing the user.
    Mirror,
    /// Eyes at the user's eyes, head hidden.
    FirstPerson,
    /// Where the solve put it.
    World,
}

/// The GPU copies of the loaded avatar for the headset and what they were
/// built from.
struct XrAvatars {
    /// Identifies the avatar they were built for (sha256 or name, sizes).
    key: String,
    third_person: AvatarId,
    first_person: AvatarId,
    /// Eye point `(joint, bind-pose position, model space)`.
    eye: Option<(usize, Vec3)>,
}

/// A wrapped framebuffer kept between calls (the XR layer's stays the same
/// object from frame to frame).
struct Wrapped {
    framebuffer: Option<web_sys::WebGlFramebuffer>,
    width: u32,
    height: u32,
    view: wgpu::TextureView,
}

/// The XR render state of an [`App`].
pub(super) struct XrState {
    mode: XrMode,
    /// The anchored mirror reflection (`None`: anchor at the next viewer pose).
    mirror: Option<Mat4>,
    world_from_viewer: Option<Affine3A>,
    avatars: Option<XrAvatars>,
    wrapped: Option<Wrapped>,
    no_overlays: Overlays,
    last_call_ms: f64,
}

impl Default for XrState {
    fn default() -> Self {
        Self {
            mode: XrMode::Mirror,
            mirror: None,
            world_from_viewer: None,
            avatars: None,
            wrapped: None,
            no_overlays: Overlays::default(),
            last_call_ms: f64::NAN,
        }
    }
}

/// A column-major 4×4 matrix from JS (16 finite numbers).
fn mat4_of(m: &[f32], what: &str) -> Result<Mat4, JsError> {
    if m.len() != 16 || !m.iter().all(|x| x.is_finite()) {
        return Err(JsError::new(&format!(
            "XR: {what} must be 16 finite numbers (column-major), got {} values",
            m.len()
        )));
    }
    Ok(Mat4::from_cols_slice(m))
}

/// A WebXR / WebGL projection (clip z in −w..w) as wgpu's (0..w):
/// `z' = (z + w) / 2`. Identity: a point at NDC z = −1 maps to 0, +1 to 1.
fn gl_to_wgpu_depth(clip_from_view_gl: Mat4) -> Mat4 {
    let z = Mat4::from_cols(
        glam::Vec4::X,
        glam::Vec4::Y,
        glam::Vec4::new(0.0, 0.0, 0.5, 0.0),
        glam::Vec4::new(0.0, 0.0, 0.5, 1.0),
    );
    z * clip_from_view_gl
}

#[wasm_bindgen]
impl App {
    /// Creates the app like `App.new`, with the backend chosen by name:
    /// `"webgl2"` (what the XR path needs), `"webgpu"` or `"auto"`.
    pub async fn new_with_backend(
        canvas: web_sys::HtmlCanvasElement,
        backend: &str,
    ) -> Result<App, JsError> {
        let force_gl = match backend {
            "webgl2" => true,
            "webgpu" | "auto" | "" => false,
            other => {
                return Err(JsError::new(&format!(
                    "unknown backend '{other}' (webgl2, webgpu or auto)"
                )))
            }
        };
        App::create_on(canvas, force_gl).await
    }

    /// The `WebGL2RenderingContext` wgpu draws with (the page canvas's), for
    /// `makeXRCompatible()` and `new XRWebGLLayer(session, gl)`; `null` on
    /// the WebGPU backend.
    pub fn webgl_context(&self) -> Option<web_sys::WebGl2RenderingContext> {
        if self.gpu.backend != super::super::gpu::Backend::WebGl2 {
            return None;
        }
        // SAFETY: only reads the context handle of the device's adapter.
        let hal = unsafe { self.gpu.device.as_hal::<wgpu::hal::api::Gles>() }?;
        Some(hal.context().webgl2_context.clone())
    }

    /// Chooses how the avatar appears in the headset: `mirror` (default),
    /// `first-person` or `world`. Throws for anything else.
    pub fn set_xr_mode(&mut self, mode: &str) -> Result<(), JsError> {
        self.xr.mode = match mode {
            "mirror" => XrMode::Mirror,
            "first-person" => XrMode::FirstPerson,
            "world" => XrMode::World,
            other => {
                return Err(JsError::new(&format!(
                    "unknown XR mode '{other}' (mirror, first-person or world)"
                )))
            }
        };
        Ok(())
    }

    /// The viewer (head) pose of this frame, `XRViewerPose.transform.matrix`
    /// (column-major, world = the XR reference space, metres). The first
    /// one after a start or [`App::recentre_xr_mirror`] anchors the mirror.
    pub fn set_xr_viewer(&mut self, world_from_viewer: &[f32]) -> Result<(), JsError> {
        let m = mat4_of(world_from_viewer, "world_from_viewer")?;
        let a = Affine3A::from_mat4(m);
        self.xr.world_from_viewer = Some(a);
        if self.xr.mirror.is_none() {
            self.xr.mirror = Some(mirror_reflection(&a, MIRROR_DISTANCE_M));
        }
        Ok(())
    }

    /// Re-anchors the mirror at the next viewer pose (the user turned round).
    pub fn recentre_xr_mirror(&mut self) {
        self.xr.mirror = None;
    }

    /// Draws the floor or not (page and headset).
    pub fn set_floor(&mut self, on: bool) {
        self.renderer.settings.floor = on;
    }

    /// Draws one eye into `framebuffer` (a `WebGLFramebuffer` of this app's
    /// WebGL2 context — the XR layer's — or `null` for the canvas's
    /// default framebuffer), `fb_width × fb_height` pixels, in the viewport
    /// `x, y, w, h` (GL window pixels, origin bottom left, as
    /// `XRWebGLLayer.getViewport` gives). `view_from_world` and
    /// `clip_from_view` are column-major 4×4 (`XRView.transform.inverse.matrix`
    /// and `XRView.projectionMatrix`, GL depth −1..1). `clear`: clear the
    /// whole framebuffer first (the first eye), else keep it.
    ///
    /// Throws on the WebGPU backend, for malformed matrices or a viewport
    /// outside the framebuffer, and when no avatar is loaded.
    #[allow(clippy::too_many_arguments)]
    pub fn render_xr_view(
        &mut self,
        framebuffer: Option<web_sys::WebGlFramebuffer>,
        fb_width: u32,
        fb_height: u32,
        x: f32,
        y: f32,
        w: f32,
        h: f32,
        view_from_world: &[f32],
        clip_from_view: &[f32],
        clear: bool,
    ) -> Result<(), JsError> {
        let t0 = now_ms();
        if self.gpu.backend != super::super::gpu::Backend::WebGl2 {
            return Err(JsError::new(
                "the XR path needs the WebGL2 backend; open with ?backend=webgl2",
            ));
        }
        let view_from_world = mat4_of(view_from_world, "view_from_world")?;
        let clip_from_view = gl_to_wgpu_depth(mat4_of(clip_from_view, "clip_from_view")?);
        let max = self.gpu.device.limits().max_texture_dimension_2d;
        if fb_width == 0 || fb_height == 0 || fb_width > max || fb_height > max {
            return Err(JsError::new(&format!(
                "XR: framebuffer size {fb_width}×{fb_height} outside 1..={max}"
            )));
        }
        self.ensure_xr_avatars().map_err(js_err)?;
        let view = View::from_pose(view_from_world.inverse(), clip_from_view);
        let world_from_head = self
            .xr
            .world_from_viewer
            .unwrap_or_else(|| Affine3A::from_mat4(view_from_world.inverse()));
        let color = self.wrap_framebuffer(framebuffer, fb_width, fb_height);
        let placement = self.place_xr_avatar(&world_from_head).map_err(js_err)?;
        self.renderer.set_overlays(&self.xr.no_overlays);
        for &id in &self.view_ids {
            self.renderer
                .set_avatar_visible(id, false)
                .map_err(js_err)?;
        }
        let light = self.renderer.settings.light_dir_ws;
        if let Some(m) = placement.filter(|_| self.xr.mode == XrMode::Mirror) {
            self.renderer.settings.light_dir_ws = m.transform_vector3(light);
        }
        let target = RenderTarget {
            color: &color,
            width: fb_width,
            height: fb_height,
            viewport: Some([x, y, w, h]),
            clear,
        };
        let mut encoder = self
            .gpu
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("selftouch xr eye"),
            });
        let drawn = self
            .renderer
            .render_view_bottom_up_as(&mut encoder, &target, XR_FORMAT, &view);
        self.renderer.settings.light_dir_ws = light;
        // The page's views again, the headset's copies hidden.
        for (k, &id) in self.view_ids.iter().enumerate() {
            let shown = self.session.view_visible(k);
            self.renderer
                .set_avatar_visible(id, shown)
                .map_err(js_err)?;
        }
        if let Some(a) = &self.xr.avatars {
            self.renderer
                .set_avatar_visible(a.third_person, false)
                .map_err(js_err)?;
            self.renderer
                .set_avatar_visible(a.first_person, false)
                .map_err(js_err)?;
        }
        drawn.map_err(js_err)?;
        self.gpu.queue.submit([encoder.finish()]);
        self.xr.last_call_ms = now_ms() - t0;
        Ok(())
    }

    /// Solves the current frame without drawing the page canvas: what an XR
    /// frame calls before its [`App::render_xr_view`]s (`App.frame()` would
    /// also draw and present the canvas, which with a `null` layer
    /// framebuffer is the headset's image). Errors are thrown and kept in
    /// `status().errors`.
    pub fn solve_xr_frame(&mut self) -> Result<(), JsError> {
        if let Err(e) = self.session.solve(&now_ms) {
            self.session.push_error(e.to_string());
            return Err(js_err(e));
        }
        Ok(())
    }

    /// Milliseconds the last [`App::render_xr_view`] call took on the main
    /// thread (recording and submitting; the GPU may still be working).
    /// NaN before the first call.
    pub fn xr_view_ms(&self) -> f64 {
        self.xr.last_call_ms
    }
}

impl App {
    /// Builds the headset's two copies of the loaded avatar (third person,
    /// first person) when the avatar changed since the last call.
    fn ensure_xr_avatars(&mut self) -> crate::Result<()> {
        let Some(avatar) = self.session.avatar() else {
            return Err(crate::Error::invalid("XR", "no avatar loaded"));
        };
        let vertices: usize = avatar.meshes.iter().map(|m| m.positions.len()).sum();
        let key = format!(
            "{}|{}|{}|{vertices}",
            self.session.avatar_sha256().unwrap_or(""),
            avatar.name,
            avatar.skeleton.len()
        );
        if self.xr.avatars.as_ref().is_some_and(|a| a.key == key) {
            return Ok(());
        }
        if let Some(old) = self.xr.avatars.take() {
            self.renderer.remove_avatar(old.third_person)?;
            self.renderer.remove_avatar(old.first_person)?;
        }
        let map = map_humanoid(&avatar.skeleton, &avatar.humanoid_hints, None)?;
        let head = map.joint(HumanBone::Head);
        let eye = eye_point(avatar, &map);
        let third = view_avatar(avatar, head, false);
        let first = view_avatar(avatar, head, true);
        let third_person = self
            .renderer
            .add_avatar(&AvatarGpuInput::from_avatar(&third)?);
        let first_person = self
            .renderer
            .add_avatar(&AvatarGpuInput::from_avatar(&first)?);
        for id in [third_person, first_person] {
            self.renderer.set_avatar_visible(id, false)?;
            for (i, img) in self.textures.iter().enumerate() {
                if let Some(img) = img {
                    self.renderer
                        .set_texture_rgba(id, i, img.width, img.height, &img.pixels)?;
                }
            }
        }
        self.xr.avatars = Some(XrAvatars {
            key,
            third_person,
            first_person,
            eye,
        });
        Ok(())
    }

    /// Poses and shows the headset copy for the mode; returns the mirror
    /// reflection when it applied one.
    fn place_xr_avatar(&mut self, world_from_head: &Affine3A) -> crate::Result<Option<Mat4>> {
        let k = if self.session.view_count() > 1 { 1 } else { 0 };
        let skin = self.session.skin_matrices(k);
        let a = self
            .xr
            .avatars
            .as_ref()
            .expect("built by ensure_xr_avatars");
        let (id, world_from_model, reflection) = match self.xr.mode {
            XrMode::World => (a.third_person, Mat4::IDENTITY, None),
            XrMode::Mirror => {
                let m = *self
                    .xr
                    .mirror
                    .get_or_insert_with(|| mirror_reflection(world_from_head, MIRROR_DISTANCE_M));
                (a.third_person, m, Some(m))
            }
            XrMode::FirstPerson => {
                let eye_ws = a
                    .eye
                    .filter(|&(j, _)| j < skin.len())
                    .map(|(j, p)| skin[j].transform_point3(p));
                let m = eye_ws.map_or(Mat4::IDENTITY, |e| {
                    first_person_placement(world_from_head, e)
                });
                (a.first_person, m, None)
            }
        };
        let other = if id == a.third_person {
            a.first_person
        } else {
            a.third_person
        };
        self.renderer.set_avatar_pose(id, world_from_model, skin)?;
        self.renderer.set_avatar_visible(id, true)?;
        self.renderer.set_avatar_visible(other, false)?;
        Ok(reflection)
    }

    /// The wgpu view of `framebuffer` (wrapped once, kept while the same
    /// framebuffer and size come back).
    fn wrap_framebuffer(
        &mut self,
        framebuffer: Option<web_sys::WebGlFramebuffer>,
        width: u32,
        height: u32,
    ) -> wgpu::TextureView {
        if let Some(w) = &self.xr.wrapped {
            let same_fb = match (&w.framebuffer, &framebuffer) {
                (None, None) => true,
                (Some(a), Some(b)) => js_sys::Object::is(a, b),
                _ => false,
            };
            if same_fb && w.width == width && w.height == height {
                return w.view.clone();
            }
        }
        use wgpu::hal::gles;
        let inner = match &framebuffer {
            Some(fb) => gles::TextureInner::ExternalFramebuffer { inner: fb.clone() },
            None => gles::TextureInner::DefaultRenderbuffer,
        };
        let hal_texture = gles::Texture {
            inner,
            mip_level_count: 1,
            array_layer_count: 1,
            format: XR_FORMAT,
            format_desc: gles::TextureFormatDesc {
                internal: GL_RGBA8,
                external: GL_RGBA,
                data_type: GL_UNSIGNED_BYTE,
            },
            copy_size: wgpu::hal::CopyExtent {
                width,
                height,
                depth: 1,
            },
            drop_guard: None,
        };
        let desc = wgpu::TextureDescriptor {
            label: Some("selftouch xr framebuffer"),
            size: wgpu::Extent3d {
                width,
                height,
                depth_or_array_layers: 1,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: XR_FORMAT,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT,
            view_formats: &[],
        };
        // SAFETY: the texture describes the framebuffer as it is (one RGBA8
        // colour image of `width × height`, of this device's GL context, as
        // the caller promises); wgpu-hal never deletes an external
        // framebuffer (no drop guard, nothing owned); it counts as
        // initialised, which a framebuffer is.
        let texture = unsafe {
            self.gpu.device.create_texture_from_hal::<gles::Api>(
                hal_texture,
                &desc,
                wgpu::wgt::TextureUses::UNINITIALIZED,
            )
        };
        let view = texture.create_view(&wgpu::TextureViewDescriptor::default());
        self.xr.wrapped = Some(Wrapped {
            framebuffer,
            width,
            height,
            view: view.clone(),
        });
        view
    }
}
