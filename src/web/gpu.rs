//! The wgpu surface on the page's canvas: WebGPU when `navigator.gpu` gives an
//! adapter, else WebGL2. Owns the device (dropping it would blank a WebGPU
//! canvas) and hands a frame's encoder and view to the renderer.

use wgpu::util::new_instance_with_webgpu_detection;

/// The graphics API the canvas ended up with.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Backend {
    /// WebGPU (`navigator.gpu`).
    WebGpu,
    /// WebGL2 through wgpu's GL backend.
    WebGl2,
}

impl Backend {
    /// `"webgpu"` or `"webgl2"`.
    pub fn name(self) -> &'static str {
        match self {
            Backend::WebGpu => "webgpu",
            Backend::WebGl2 => "webgl2",
        }
    }
}

/// Device, queue and configured surface of one canvas.
pub struct Gpu {
    /// Kept alive: the surface's instance.
    _instance: wgpu::Instance,
    /// The canvas surface.
    pub surface: wgpu::Surface<'static>,
    /// The device (never dropped while the page runs).
    pub device: wgpu::Device,
    /// Its queue.
    pub queue: wgpu::Queue,
    /// Current surface configuration (size, format).
    pub config: wgpu::SurfaceConfiguration,
    /// Which API it runs on.
    pub backend: Backend,
}

impl Gpu {
    /// Creates the surface on `canvas` (WebGL2 only when `force_webgl2`: the
    /// WebXR path needs it). Errors (as text) when neither WebGPU nor WebGL2
    /// gives an adapter and device.
    pub async fn new(
        canvas: web_sys::HtmlCanvasElement,
        force_webgl2: bool,
    ) -> Result<Self, String> {
        let (w, h) = (canvas.width().max(1), canvas.height().max(1));
        let instance = if force_webgl2 {
            let mut desc = wgpu::InstanceDescriptor::new_without_display_handle();
            desc.backends = wgpu::Backends::GL;
            wgpu::Instance::new(desc)
        } else {
            // Drops BROWSER_WEBGPU unless navigator.gpu really returns an adapter, so the
            // canvas gets only one kind of context.
            new_instance_with_webgpu_detection(
                wgpu::InstanceDescriptor::new_without_display_handle(),
            )
            .await
        };
        let surface = instance
            .create_surface(wgpu::SurfaceTarget::Canvas(canvas))
            .map_err(|e| format!("cannot create a WebGPU or WebGL2 surface on the canvas: {e}"))?;
        let adapter = instance
            .request_adapter(&wgpu::RequestAdapterOptions {
                compatible_surface: Some(&surface),
                ..Default::default()
            })
            .await
            .map_err(|e| format!("no graphics adapter (WebGPU or WebGL2): {e}"))?;
        let backend = match adapter.get_info().backend {
            wgpu::Backend::BrowserWebGpu => Backend::WebGpu,
            _ => Backend::WebGl2,
        };
        let required_limits = match backend {
            Backend::WebGpu => {
                wgpu::Limits::downlevel_defaults().using_resolution(adapter.limits())
            }
            Backend::WebGl2 => {
                wgpu::Limits::downlevel_webgl2_defaults().using_resolution(adapter.limits())
            }
        };
        let (device, queue) = adapter
            .request_device(&wgpu::DeviceDescriptor {
                label: Some("selftouch"),
                required_limits,
                ..Default::default()
            })
            .await
            .map_err(|e| format!("cannot open the graphics device: {e}"))?;
        let config = surface.get_default_config(&adapter, w, h).ok_or_else(|| {
            "the canvas surface supports no format this adapter can draw".to_string()
        })?;
        surface.configure(&device, &config);
        Ok(Self {
            _instance: instance,
            surface,
            device,
            queue,
            config,
            backend,
        })
    }

    /// The surface's texture format (`Rgba8Unorm` on WebGPU, `Rgba8UnormSrgb` on WebGL2 in practice).
    pub fn format(&self) -> wgpu::TextureFormat {
        self.config.format
    }

    /// Reconfigures for a canvas of `width × height` pixels (no-op when unchanged or zero).
    pub fn resize(&mut self, width: u32, height: u32) {
        if width == 0 || height == 0 || (width == self.config.width && height == self.config.height)
        {
            return;
        }
        self.config.width = width;
        self.config.height = height;
        self.surface.configure(&self.device, &self.config);
    }

    /// Acquires the next canvas texture, lets `draw` record into an encoder
    /// targeting its view, submits and presents. Errors (as text) when the
    /// surface cannot give a texture (reconfigures once on `Outdated`/`Lost`).
    pub fn frame(
        &mut self,
        draw: impl FnOnce(&wgpu::Device, &wgpu::Queue, &mut wgpu::CommandEncoder, &wgpu::TextureView),
    ) -> Result<(), String> {
        let texture = match self.surface.get_current_texture() {
            wgpu::CurrentSurfaceTexture::Success(t)
            | wgpu::CurrentSurfaceTexture::Suboptimal(t) => t,
            wgpu::CurrentSurfaceTexture::Timeout | wgpu::CurrentSurfaceTexture::Occluded => {
                return Ok(())
            }
            _ => {
                self.surface.configure(&self.device, &self.config);
                match self.surface.get_current_texture() {
                    wgpu::CurrentSurfaceTexture::Success(t)
                    | wgpu::CurrentSurfaceTexture::Suboptimal(t) => t,
                    _ => return Err("the canvas surface gives no texture to draw into".into()),
                }
            }
        };
        let view = texture
            .texture
            .create_view(&wgpu::TextureViewDescriptor::default());
        let mut encoder = self
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("frame"),
            });
        draw(&self.device, &self.queue, &mut encoder, &view);
        self.queue.submit([encoder.finish()]);
        self.queue.present(texture);
        Ok(())
    }
}
