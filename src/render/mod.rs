//! The wgpu renderer (feature `render`): skinned avatars, a floor with soft
//! contact shadows, and overlays, for three kinds of target — a surface
//! texture (canvas or window), an offscreen texture ([`render_to_image`]),
//! and any colour view the caller is handed (a WebXR framebuffer wrapped by
//! the page).
//!
//! Plain data in, GPU inside: the caller builds an [`AvatarGpuInput`] from a
//! [`crate::Avatar`], adds it, and each frame passes a model matrix and the
//! skin matrices `skin[j] = world_from_joint[j] · rest_world[j]⁻¹` (model
//! space, one per skeleton joint, affine; see
//! [`crate::geometry::skinning::skin_matrices`]). No simulation type holds a
//! GPU type.
//!
//! Portability (WebGPU, WebGL2 through wgpu's GL backend, native Vulkan/GL):
//! uniform buffers only (no storage buffers, no compute), every block within
//! `Limits::downlevel_webgl2_defaults()` (joint palettes are 12 KiB, see
//! [`uniforms`]). Request the device with those limits (or better) and no
//! extra features.
//!
//! Colour: shading is in linear space. If the target format is sRGB
//! (`Rgba8UnormSrgb`, WebGL2 canvas) the hardware encodes; otherwise
//! (`Rgba8Unorm` / `Bgra8Unorm`, WebGPU canvas) the shaders encode.
//!
//! Textures: the core keeps images encoded; base-colour textures start
//! white until [`Renderer::load_avatar_textures`] decodes the avatar's PNG /
//! JPEG images ([`decode`]) and uploads them with mipmaps, or the caller
//! hands decoded RGBA8 pixels to [`Renderer::set_texture_rgba`] (the page
//! can decode with `createImageBitmap` instead).
//!
//! Alpha: OPAQUE and MASK (discard below the cutoff) meshes are drawn first
//! with depth writes; BLEND meshes after them, sorted back to front by
//! their centre ([`sort`]), without depth writes. MToon materials
//! ([`crate::avatar::Toon`]) get MToon 1.0's shade colour / toony / shift
//! ramp; other materials Lambert with the scene's toon step.
//!
//! Contact shadows: each avatar's feet, toes, hands and hips cast a soft
//! Gaussian blob on the floor, darker and tighter the closer the joint is to
//! `y = 0`, gone above 0.35 m (at most [`uniforms::MAX_SHADOW_BLOBS`] in a
//! scene). No shadow maps.
//!
//! Overlays ([`Overlays`]): plain positions and colours the caller builds
//! (coarse surface elements, targets, retro-projection arrows, contacts
//! coloured by [`overlay::contact_color`]); translucent surfaces after the
//! avatars, then points and lines over everything.
//!
//! # Use (native, WebGPU or WebGL2 alike)
//! ```ignore
//! // Device with WebGL2-compatible limits (what a browser may give):
//! //   required_limits: wgpu::Limits::downlevel_webgl2_defaults().using_resolution(adapter.limits())
//! let mut r = Renderer::new(&device, &queue, surface_format); // ask the surface: Rgba8Unorm on WebGPU, Rgba8UnormSrgb on WebGL2
//! let id = r.add_avatar(&AvatarGpuInput::from_avatar(&avatar)?);
//! // per frame:
//! r.set_avatar_pose(id, world_from_model, &skin)?;   // skin[j] = world_from_joint[j] · rest_world[j]⁻¹
//! r.set_overlays(&overlays);
//! let frame = surface.get_current_texture()?;        // or an offscreen / WebXR view
//! let view = frame.texture.create_view(&Default::default());
//! let mut enc = device.create_command_encoder(&Default::default());
//! r.render(&mut enc, &view, width, height, &camera);
//! queue.submit([enc.finish()]);
//! frame.present();
//! ```
//! For a texture the caller owns (any supported format), call
//! [`Renderer::render_view_as`] with its format. For WebXR, the page wraps the
//! `XRWebGLLayer`'s WebGL framebuffer as a wgpu texture (wgpu-hal's gles
//! external framebuffer; wgpu has no WebXR API and XR layers are WebGL-only,
//! see `web/xr_render.rs`) and calls [`Renderer::render_view_bottom_up_as`]
//! once per eye, with [`View::from_pose`], the eye's viewport, and
//! `clear: false` for the second eye. Several avatars side by
//! side: one [`Renderer::add_avatar`] each, each posed with its own
//! `world_from_model` (e.g. translations of ±1 m in x).

pub mod camera;
pub mod decode;
pub mod input;
#[cfg(not(target_arch = "wasm32"))]
mod offscreen;
pub mod overlay;
mod pipelines;
#[cfg(all(test, not(target_arch = "wasm32")))]
mod shader_tests;
pub mod sort;
pub mod uniforms;

use glam::{Mat4, Vec3};
use wgpu::util::DeviceExt;

pub use camera::{Camera, View};
pub use decode::{decode_image, Rgba8Image};
pub use input::{AvatarGpuInput, GpuMaterialInput, GpuMeshInput, MeshVertex, MAX_PALETTE_JOINTS};
#[cfg(not(target_arch = "wasm32"))]
pub use offscreen::render_to_image;
pub use overlay::{
    build_overlay_vertices, build_surface_vertices, contact_color, OverlayVertex, Overlays,
};
pub use pipelines::{is_supported_target, DEPTH_FORMAT};
/// The wgpu this renderer is built on (use it to create devices and views of the same version).
pub use wgpu;

use crate::avatar::{AlphaMode, Avatar};
use crate::error::{Error, Result, Warning};
use pipelines::Pipelines;
use uniforms::*;

/// Handle of an avatar added to a [`Renderer`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct AvatarId(pub usize);

/// Scene-wide look: light, ambient, floor, line width. Linear colours.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SceneSettings {
    /// Direction *towards* the directional light (any length > 0), world.
    pub light_dir_ws: Vec3,
    /// Directional light colour × intensity, linear rgb.
    pub light_color: [f32; 3],
    /// Ambient from above, linear rgb.
    pub sky_color: [f32; 3],
    /// Ambient from below, linear rgb.
    pub ground_color: [f32; 3],
    /// Clear colour and the colour the floor fades into, linear rgb.
    pub background: [f32; 3],
    /// Toon step strength 0..1 (0 = plain Lambert).
    pub toon: f32,
    /// Floor checker square size, metres.
    pub checker_m: f32,
    /// Floor radius where the fade to background starts and ends, metres.
    pub floor_fade_m: (f32, f32),
    /// Overlay line width, pixels.
    pub line_width_px: f32,
    /// Whether the floor is drawn.
    pub floor: bool,
}

impl Default for SceneSettings {
    fn default() -> Self {
        Self {
            light_dir_ws: Vec3::new(0.4, 1.0, 0.6),
            light_color: [0.75, 0.72, 0.68],
            sky_color: [0.42, 0.45, 0.50],
            ground_color: [0.20, 0.18, 0.16],
            background: [0.16, 0.18, 0.22],
            toon: 0.3,
            checker_m: 0.5,
            floor_fade_m: (4.0, 12.0),
            line_width_px: 2.0,
            floor: true,
        }
    }
}

/// Where [`Renderer::render_view`] draws.
#[derive(Clone, Copy, Debug)]
pub struct RenderTarget<'a> {
    /// Colour view in the renderer's target format.
    pub color: &'a wgpu::TextureView,
    /// Size of the colour texture, pixels.
    pub width: u32,
    /// Size of the colour texture, pixels.
    pub height: u32,
    /// Sub-rectangle `(x, y, w, h)` in pixels to draw into (a WebXR eye);
    /// `None` = whole texture.
    pub viewport: Option<[f32; 4]>,
    /// Clear the colour to the background first (`false` keeps what is
    /// there, e.g. the other eye). Depth is always cleared.
    pub clear: bool,
}

struct GpuMesh {
    vertices: wgpu::Buffer,
    indices: wgpu::Buffer,
    index_count: u32,
    material: usize,
    palette: usize,
    centre_ms: Vec3,
    anchor_joint: Option<usize>,
    /// Current world position of `centre_ms` (for blend sorting).
    centre_ws: Vec3,
}

struct GpuMaterial {
    input: GpuMaterialInput,
    uniform: wgpu::Buffer,
    bind_group: wgpu::BindGroup,
}

struct GpuAvatar {
    joint_count: usize,
    palettes: Vec<(Vec<u32>, wgpu::Buffer)>,
    avatar_uniform: wgpu::Buffer,
    /// One per palette (avatar uniform + that palette).
    bind_groups: Vec<wgpu::BindGroup>,
    meshes: Vec<GpuMesh>,
    materials: Vec<GpuMaterial>,
    textures: Vec<Option<wgpu::TextureView>>,
    visible: bool,
    world_from_model: Mat4,
    /// `world_from_model` reflects (negative determinant, e.g. a mirror):
    /// its triangles wind the other way on screen.
    mirrored: bool,
    tint: [f32; 4],
    shadow_joints: Vec<(usize, Vec3, f32)>,
    /// Current world positions of the shadow joints.
    shadow_ws: Vec<Vec3>,
}

/// The renderer. Keeps clones of the device and queue (cheap handles).
pub struct Renderer {
    device: wgpu::Device,
    queue: wgpu::Queue,
    format: wgpu::TextureFormat,
    pipelines: Pipelines,
    view_buffer: wgpu::Buffer,
    scene_buffer: wgpu::Buffer,
    frame_bind_group: wgpu::BindGroup,
    white: wgpu::TextureView,
    sampler: wgpu::Sampler,
    avatars: Vec<Option<GpuAvatar>>,
    overlay_vertices: Vec<OverlayVertex>,
    overlay_buffer: Option<(wgpu::Buffer, u64)>,
    overlay_count: u32,
    surface_vertices: Vec<OverlayVertex>,
    surface_buffer: Option<(wgpu::Buffer, u64)>,
    surface_count: u32,
    surface_depth_test: bool,
    /// Scratch for blend sorting: (avatar slot, mesh index) and centres.
    blend_draws: Vec<(usize, usize)>,
    blend_centres: Vec<Vec3>,
    blend_order: Vec<usize>,
    depth: Option<(wgpu::TextureView, u32, u32)>,
    next_slot: u64,
    joints_scratch: Box<JointUniforms>,
    /// Scene look; changes apply at the next render.
    pub settings: SceneSettings,
}

fn material_uniforms(m: &GpuMaterialInput) -> MaterialUniforms {
    let cutoff = match m.alpha_mode {
        AlphaMode::Mask { cutoff } => cutoff,
        _ => -1.0,
    };
    let (toony, shift, shade) = match m.toon {
        Some(t) => (
            t.shading_toony.clamp(0.0, 1.0),
            t.shading_shift,
            [t.shade_color[0], t.shade_color[1], t.shade_color[2], 0.0],
        ),
        None => (-1.0, 0.0, [0.0; 4]),
    };
    MaterialUniforms {
        base_color: m.base_color,
        params: [cutoff, if m.double_sided { 1.0 } else { 0.0 }, toony, shift],
        shade,
    }
}

fn srgb_encode(c: f32) -> f32 {
    if c <= 0.0031308 {
        c * 12.92
    } else {
        1.055 * c.powf(1.0 / 2.4) - 0.055
    }
}

impl Renderer {
    /// Creates the pipelines for colour targets of `target_format` (the
    /// canvas/surface format, or `Rgba8UnormSrgb` offscreen).
    pub fn new(
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        target_format: wgpu::TextureFormat,
    ) -> Self {
        let pipelines = Pipelines::new(device, target_format);
        let view_buffer = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("selftouch views"),
            size: VIEW_SLOT_STRIDE * VIEW_SLOTS,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let scene_buffer = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("selftouch scene"),
            size: std::mem::size_of::<SceneUniforms>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let frame_bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("selftouch frame"),
            layout: &pipelines.frame_layout,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: wgpu::BindingResource::Buffer(wgpu::BufferBinding {
                        buffer: &view_buffer,
                        offset: 0,
                        size: wgpu::BufferSize::new(std::mem::size_of::<ViewUniforms>() as u64),
                    }),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: scene_buffer.as_entire_binding(),
                },
            ],
        });
        let white = Self::make_texture(
            device,
            queue,
            &[Rgba8Image {
                width: 1,
                height: 1,
                pixels: vec![255; 4],
            }],
        );
        let sampler = device.create_sampler(&wgpu::SamplerDescriptor {
            label: Some("selftouch base colour"),
            address_mode_u: wgpu::AddressMode::Repeat,
            address_mode_v: wgpu::AddressMode::Repeat,
            mag_filter: wgpu::FilterMode::Linear,
            min_filter: wgpu::FilterMode::Linear,
            mipmap_filter: wgpu::MipmapFilterMode::Linear,
            ..Default::default()
        });
        Self {
            device: device.clone(),
            queue: queue.clone(),
            format: target_format,
            pipelines,
            view_buffer,
            scene_buffer,
            frame_bind_group,
            white,
            sampler,
            avatars: Vec::new(),
            overlay_vertices: Vec::new(),
            overlay_buffer: None,
            overlay_count: 0,
            surface_vertices: Vec::new(),
            surface_buffer: None,
            surface_count: 0,
            surface_depth_test: false,
            blend_draws: Vec::new(),
            blend_centres: Vec::new(),
            blend_order: Vec::new(),
            depth: None,
            next_slot: 0,
            joints_scratch: Box::new(JointUniforms {
                rows: [[0.0; 4]; 3 * MAX_PALETTE_JOINTS],
            }),
            settings: SceneSettings::default(),
        }
    }

    /// The colour format the pipelines were built for.
    pub fn target_format(&self) -> wgpu::TextureFormat {
        self.format
    }

    /// A sampled sRGB texture from a mip chain (level 0 first, each level
    /// half the previous one, as [`decode::mip_chain`] builds).
    fn make_texture(
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        levels: &[Rgba8Image],
    ) -> wgpu::TextureView {
        let size = wgpu::Extent3d {
            width: levels[0].width,
            height: levels[0].height,
            depth_or_array_layers: 1,
        };
        let texture = device.create_texture(&wgpu::TextureDescriptor {
            label: Some("selftouch base colour"),
            size,
            mip_level_count: levels.len() as u32,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: wgpu::TextureFormat::Rgba8UnormSrgb,
            usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
            view_formats: &[],
        });
        for (level, img) in levels.iter().enumerate() {
            queue.write_texture(
                wgpu::TexelCopyTextureInfo {
                    texture: &texture,
                    mip_level: level as u32,
                    origin: wgpu::Origin3d::ZERO,
                    aspect: wgpu::TextureAspect::All,
                },
                &img.pixels,
                wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(4 * img.width),
                    rows_per_image: Some(img.height),
                },
                wgpu::Extent3d {
                    width: img.width,
                    height: img.height,
                    depth_or_array_layers: 1,
                },
            );
        }
        texture.create_view(&wgpu::TextureViewDescriptor::default())
    }

    fn material_bind_group(
        &self,
        uniform: &wgpu::Buffer,
        texture: &wgpu::TextureView,
    ) -> wgpu::BindGroup {
        self.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("selftouch material"),
            layout: &self.pipelines.material_layout,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: uniform.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: wgpu::BindingResource::TextureView(texture),
                },
                wgpu::BindGroupEntry {
                    binding: 2,
                    resource: wgpu::BindingResource::Sampler(&self.sampler),
                },
            ],
        })
    }

    /// Uploads an avatar, initially visible, at the origin, in its bind pose
    /// (all skin matrices identity), untinted.
    pub fn add_avatar(&mut self, input: &AvatarGpuInput) -> AvatarId {
        let d = &self.device;
        let avatar_uniform = d.create_buffer(&wgpu::BufferDescriptor {
            label: Some("selftouch avatar"),
            size: std::mem::size_of::<AvatarUniforms>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let identity: Vec<Mat4> = vec![Mat4::IDENTITY; input.joint_count.max(1)];
        let mut palettes = Vec::new();
        let mut bind_groups = Vec::new();
        for p in &input.palettes {
            let mut ju = JointUniforms {
                rows: [[0.0; 4]; 3 * MAX_PALETTE_JOINTS],
            };
            pack_palette(&identity, p, &mut ju);
            let buffer = d.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("selftouch joints"),
                contents: bytemuck::bytes_of(&ju),
                usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            });
            bind_groups.push(d.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("selftouch avatar"),
                layout: &self.pipelines.avatar_layout,
                entries: &[
                    wgpu::BindGroupEntry {
                        binding: 0,
                        resource: avatar_uniform.as_entire_binding(),
                    },
                    wgpu::BindGroupEntry {
                        binding: 1,
                        resource: buffer.as_entire_binding(),
                    },
                ],
            }));
            palettes.push((p.clone(), buffer));
        }
        let meshes = input
            .meshes
            .iter()
            .filter(|m| !m.indices.is_empty())
            .map(|m| GpuMesh {
                vertices: d.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                    label: Some("selftouch vertices"),
                    contents: bytemuck::cast_slice(&m.vertices),
                    usage: wgpu::BufferUsages::VERTEX,
                }),
                indices: d.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                    label: Some("selftouch indices"),
                    contents: bytemuck::cast_slice(&m.indices),
                    usage: wgpu::BufferUsages::INDEX,
                }),
                index_count: m.indices.len() as u32,
                material: m.material,
                palette: m.palette,
                centre_ms: m.centre_ms,
                anchor_joint: m.anchor_joint.filter(|&j| j < input.joint_count),
                centre_ws: m.centre_ms,
            })
            .collect();
        let materials = input
            .materials
            .iter()
            .map(|m| {
                let uniform = d.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                    label: Some("selftouch material"),
                    contents: bytemuck::bytes_of(&material_uniforms(m)),
                    usage: wgpu::BufferUsages::UNIFORM,
                });
                let bind_group = self.material_bind_group(&uniform, &self.white);
                GpuMaterial {
                    input: m.clone(),
                    uniform,
                    bind_group,
                }
            })
            .collect();
        let mut avatar = GpuAvatar {
            joint_count: input.joint_count,
            palettes,
            avatar_uniform,
            bind_groups,
            meshes,
            materials,
            textures: vec![None; input.image_count],
            visible: true,
            world_from_model: Mat4::IDENTITY,
            mirrored: false,
            tint: [1.0, 1.0, 1.0, 0.0],
            shadow_joints: input.shadow_joints.clone(),
            shadow_ws: input.shadow_joints.iter().map(|s| s.1).collect(),
        };
        self.write_avatar_uniform(&mut avatar);
        self.avatars.push(Some(avatar));
        AvatarId(self.avatars.len() - 1)
    }

    fn write_avatar_uniform(&self, a: &mut GpuAvatar) {
        let u = AvatarUniforms {
            world_from_model: a.world_from_model.to_cols_array_2d(),
            tint: a.tint,
        };
        self.queue
            .write_buffer(&a.avatar_uniform, 0, bytemuck::bytes_of(&u));
    }

    fn avatar_mut(&mut self, id: AvatarId) -> Result<&mut GpuAvatar> {
        self.avatars
            .get_mut(id.0)
            .and_then(|a| a.as_mut())
            .ok_or_else(|| Error::invalid("render", format!("no avatar {}", id.0)))
    }

    /// Removes an avatar; its id becomes invalid (ids are not reused).
    pub fn remove_avatar(&mut self, id: AvatarId) -> Result<()> {
        self.avatar_mut(id)?;
        self.avatars[id.0] = None;
        Ok(())
    }

    /// Sets an avatar's pose: `world_from_model` places it in the scene
    /// (side by side avatars: different translations), and `skin[j] =
    /// world_from_joint[j] · rest_world[j]⁻¹` (model space, affine) for every
    /// skeleton joint `j`. Rigid meshes use their joint's matrix, static
    /// meshes the identity. A reflecting `world_from_model` (negative
    /// determinant, e.g. [`crate::geometry::first_person::mirror_reflection`]
    /// applied on the left) is drawn with its front faces kept.
    ///
    /// Errors if the id is unknown, `skin.len()` differs from the avatar's
    /// joint count, or a matrix is not finite (the previous pose stays).
    pub fn set_avatar_pose(
        &mut self,
        id: AvatarId,
        world_from_model: Mat4,
        skin: &[Mat4],
    ) -> Result<()> {
        let mut scratch = std::mem::replace(
            &mut self.joints_scratch,
            Box::new(bytemuck::Zeroable::zeroed()),
        );
        let result = (|| {
            let queue = self.queue.clone();
            let a = self.avatar_mut(id)?;
            if skin.len() != a.joint_count {
                return Err(Error::invalid(
                    "render: set_avatar_pose",
                    format!("{} skin matrices for {} joints", skin.len(), a.joint_count),
                ));
            }
            if !world_from_model.is_finite() || !skin.iter().all(|m| m.is_finite()) {
                return Err(Error::invalid(
                    "render: set_avatar_pose",
                    "non-finite matrix",
                ));
            }
            a.world_from_model = world_from_model;
            a.mirrored = world_from_model.determinant() < 0.0;
            for (palette, buffer) in &a.palettes {
                pack_palette(skin, palette, &mut scratch);
                let bytes = 48 * palette.len().max(1);
                queue.write_buffer(buffer, 0, &bytemuck::bytes_of(&*scratch)[..bytes]);
            }
            for (out, &(j, rest_ms, _)) in a.shadow_ws.iter_mut().zip(&a.shadow_joints) {
                *out = world_from_model.transform_point3(skin[j].transform_point3(rest_ms));
            }
            for m in &mut a.meshes {
                let c = m
                    .anchor_joint
                    .map_or(m.centre_ms, |j| skin[j].transform_point3(m.centre_ms));
                m.centre_ws = world_from_model.transform_point3(c);
            }
            Ok(())
        })();
        self.joints_scratch = scratch;
        result?;
        let mut a = self.avatars[id.0].take().expect("checked above");
        self.write_avatar_uniform(&mut a);
        self.avatars[id.0] = Some(a);
        Ok(())
    }

    /// Shows or hides an avatar (and its contact shadow).
    pub fn set_avatar_visible(&mut self, id: AvatarId, visible: bool) -> Result<()> {
        self.avatar_mut(id)?.visible = visible;
        Ok(())
    }

    /// Tints an avatar: `rgb = mix(base, rgba.rgb, rgba.a)` before lighting
    /// (alpha = strength; `[1, 1, 1, 0]` = no tint). Use it to tell the
    /// performer, direct and egocentric results apart.
    pub fn set_tint(&mut self, id: AvatarId, rgba: [f32; 4]) -> Result<()> {
        let mut a = self
            .avatars
            .get_mut(id.0)
            .and_then(|a| a.take())
            .ok_or_else(|| Error::invalid("render", format!("no avatar {}", id.0)))?;
        a.tint = rgba;
        self.write_avatar_uniform(&mut a);
        self.avatars[id.0] = Some(a);
        Ok(())
    }

    /// Provides the pixels of image `image_index` of an avatar (decoded by
    /// the caller: RGBA8, sRGB, rows top to bottom, `width · height · 4`
    /// bytes). Every material using that image switches to it.
    pub fn set_texture_rgba(
        &mut self,
        id: AvatarId,
        image_index: usize,
        width: u32,
        height: u32,
        rgba: &[u8],
    ) -> Result<()> {
        let ctx = format!("render: set_texture_rgba image {image_index}");
        let max = self.device.limits().max_texture_dimension_2d;
        if width == 0 || height == 0 || width > max || height > max {
            return Err(Error::invalid(
                ctx,
                format!("size {width}×{height} outside 1..={max}"),
            ));
        }
        if rgba.len() as u64 != 4 * width as u64 * height as u64 {
            return Err(Error::invalid(
                ctx,
                format!("{} bytes for {width}×{height} RGBA8", rgba.len()),
            ));
        }
        if self.avatar_mut(id)?.textures.len() <= image_index {
            return Err(Error::invalid(ctx, "no such image in the avatar"));
        }
        let chain = decode::mip_chain(
            Rgba8Image {
                width,
                height,
                pixels: rgba.to_vec(),
            },
            max,
        );
        self.install_texture(id, image_index, &chain);
        Ok(())
    }

    fn install_texture(&mut self, id: AvatarId, image_index: usize, chain: &[Rgba8Image]) {
        let view = Self::make_texture(&self.device, &self.queue, chain);
        let mut a = self.avatars[id.0].take().expect("checked by the caller");
        for m in &mut a.materials {
            if m.input.image == Some(image_index) {
                m.bind_group = self.material_bind_group(&m.uniform, &view);
            }
        }
        a.textures[image_index] = Some(view);
        self.avatars[id.0] = Some(a);
    }

    /// Decodes the base-colour images of `avatar` (the one `id` was built
    /// from: same images in the same order) and uploads them with mipmaps;
    /// images larger than the device's texture limit are scaled down by
    /// halving. Images no material uses are skipped.
    ///
    /// An image that fails to decode stays white and yields a [`Warning`]
    /// naming it (`avatar image 3: PNG: …`); errors only if `id` is unknown
    /// or `avatar` has a different image count than the uploaded one.
    pub fn load_avatar_textures(&mut self, id: AvatarId, avatar: &Avatar) -> Result<Vec<Warning>> {
        let max = self.device.limits().max_texture_dimension_2d;
        let a = self.avatar_mut(id)?;
        if a.textures.len() != avatar.images.len() {
            return Err(Error::invalid(
                "render: load_avatar_textures",
                format!(
                    "avatar has {} images, the uploaded one {}",
                    avatar.images.len(),
                    a.textures.len()
                ),
            ));
        }
        let used: Vec<usize> = {
            let mut u: Vec<usize> = a.materials.iter().filter_map(|m| m.input.image).collect();
            u.sort_unstable();
            u.dedup();
            u
        };
        let mut warnings = Vec::new();
        for i in used {
            let context = format!("avatar image {i}");
            match decode_image(&avatar.images[i], &context) {
                Ok(img) => self.install_texture(id, i, &decode::mip_chain(img, max)),
                Err(e) => warnings.push(Warning::new(context, format!("{e}; drawn untextured"))),
            }
        }
        Ok(warnings)
    }

    /// Replaces the overlays (built into GPU vertices now; drawn by every
    /// following render until replaced). Reuses its buffers: no allocation
    /// once they are large enough.
    pub fn set_overlays(&mut self, overlays: &Overlays) {
        let mut v = std::mem::take(&mut self.overlay_vertices);
        build_overlay_vertices(overlays, &mut v);
        Self::upload_vertices(&self.device, &self.queue, &mut self.overlay_buffer, &v);
        self.overlay_count = v.len() as u32;
        self.overlay_vertices = v;
        let mut v = std::mem::take(&mut self.surface_vertices);
        build_surface_vertices(overlays, &mut v);
        Self::upload_vertices(&self.device, &self.queue, &mut self.surface_buffer, &v);
        self.surface_count = v.len() as u32;
        self.surface_vertices = v;
        self.surface_depth_test = overlays.surface_depth_test;
    }

    /// Writes `v` into `slot`'s vertex buffer, growing it (powers of two,
    /// ≥ 4 KiB) when too small.
    fn upload_vertices(
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        slot: &mut Option<(wgpu::Buffer, u64)>,
        v: &[OverlayVertex],
    ) {
        let bytes = std::mem::size_of_val(v) as u64;
        if bytes > slot.as_ref().map_or(0, |b| b.1) {
            let size = bytes.next_power_of_two().max(4096);
            *slot = Some((
                device.create_buffer(&wgpu::BufferDescriptor {
                    label: Some("selftouch overlays"),
                    size,
                    usage: wgpu::BufferUsages::VERTEX | wgpu::BufferUsages::COPY_DST,
                    mapped_at_creation: false,
                }),
                size,
            ));
        }
        if let (Some((buffer, _)), true) = (slot.as_ref(), bytes > 0) {
            queue.write_buffer(buffer, 0, bytemuck::cast_slice(v));
        }
    }

    fn scene_uniforms(&self) -> SceneUniforms {
        let s = &self.settings;
        let mut blobs = [[0.0f32; 4]; MAX_SHADOW_BLOBS];
        let mut n = 0;
        for a in self.avatars.iter().flatten().filter(|a| a.visible) {
            for (p, &(_, _, radius)) in a.shadow_ws.iter().zip(&a.shadow_joints) {
                // Darkness falls linearly to 0 at 0.35 m; the blob widens with height.
                let h = p.y.max(0.0);
                let darkness = 0.6 * (1.0 - h / 0.35);
                if darkness > 0.0 && n < MAX_SHADOW_BLOBS {
                    blobs[n] = [p.x, p.z, radius * (1.0 + 2.0 * h), darkness];
                    n += 1;
                }
            }
        }
        let l = s.light_dir_ws.try_normalize().unwrap_or(Vec3::Y);
        let c3 = |c: [f32; 3], w: f32| [c[0], c[1], c[2], w];
        SceneUniforms {
            light_dir: c3(l.to_array(), 0.0),
            light_color: c3(s.light_color, s.toon.clamp(0.0, 1.0)),
            sky_color: c3(s.sky_color, 0.0),
            ground_color: c3(s.ground_color, 0.0),
            floor: [
                s.checker_m.max(1e-3),
                n as f32,
                s.floor_fade_m.0,
                s.floor_fade_m.1.max(s.floor_fade_m.0 + 1e-3),
            ],
            background: c3(s.background, 0.0),
            blobs,
        }
    }

    fn depth_view(&mut self, width: u32, height: u32) -> wgpu::TextureView {
        match &self.depth {
            Some((v, w, h)) if *w == width && *h == height => v.clone(),
            _ => {
                let t = self.device.create_texture(&wgpu::TextureDescriptor {
                    label: Some("selftouch depth"),
                    size: wgpu::Extent3d {
                        width,
                        height,
                        depth_or_array_layers: 1,
                    },
                    mip_level_count: 1,
                    sample_count: 1,
                    dimension: wgpu::TextureDimension::D2,
                    format: DEPTH_FORMAT,
                    usage: wgpu::TextureUsages::RENDER_ATTACHMENT,
                    view_formats: &[],
                });
                let v = t.create_view(&wgpu::TextureViewDescriptor::default());
                self.depth = Some((v.clone(), width, height));
                v
            }
        }
    }

    /// Draws the scene seen by the orbit `camera` into the whole of
    /// `target` (`width × height` pixels, the renderer's target format),
    /// clearing it first. The camera's aspect is replaced by `width / height`.
    pub fn render(
        &mut self,
        encoder: &mut wgpu::CommandEncoder,
        target: &wgpu::TextureView,
        width: u32,
        height: u32,
        camera: &Camera,
    ) {
        let cam = Camera {
            aspect: width.max(1) as f32 / height.max(1) as f32,
            ..*camera
        };
        let t = RenderTarget {
            color: target,
            width,
            height,
            viewport: None,
            clear: true,
        };
        self.render_view(encoder, &t, &cam.view());
    }

    /// Draws the scene for explicit view matrices (a WebXR eye, or
    /// [`Camera::view`]) into `target`, a view of the renderer's target
    /// format. Up to [`VIEW_SLOTS`] calls may be recorded before one
    /// `queue.submit`, each with its own view.
    pub fn render_view(
        &mut self,
        encoder: &mut wgpu::CommandEncoder,
        target: &RenderTarget,
        view: &View,
    ) {
        let set = self.pipelines.index_for(&self.device, self.format);
        self.draw(encoder, target, set, self.format.is_srgb(), view, false);
    }

    /// Like [`Renderer::render_view`] for a colour view of another
    /// `format` (a WebXR layer's framebuffer, a texture the caller owns):
    /// `target.width × target.height` is the size of that texture in
    /// pixels, `target.viewport` the part drawn. Pipelines for a new format
    /// are built on first use (a few milliseconds) and kept.
    ///
    /// Errors (drawing nothing) if `format` is not [`is_supported_target`]
    /// or the viewport lies outside the texture.
    pub fn render_view_as(
        &mut self,
        encoder: &mut wgpu::CommandEncoder,
        target: &RenderTarget,
        format: wgpu::TextureFormat,
        view: &View,
    ) -> Result<()> {
        self.render_view_oriented(encoder, target, format, view, false)
    }

    /// Like [`Renderer::render_view_as`] for a target whose rows run bottom
    /// up as OpenGL's do, and which is read by someone expecting that: a
    /// WebGL framebuffer wrapped as a wgpu texture (wgpu-hal's gles
    /// `TextureInner::ExternalFramebuffer`, the WebXR layer's framebuffer).
    ///
    /// Why: wgpu's GL backend stores every image top row first (naga flips
    /// clip-space y in the vertex shaders it emits and swaps the front-face
    /// winding to match), which is right for wgpu's own textures but leaves
    /// an external framebuffer upside down for the compositor. This draws
    /// with clip y negated and the winding swapped back, so the image lands
    /// upright in GL's convention; `target.viewport` is then in GL's window
    /// coordinates (origin bottom left), exactly what
    /// `XRWebGLLayer.getViewport()` gives.
    pub fn render_view_bottom_up_as(
        &mut self,
        encoder: &mut wgpu::CommandEncoder,
        target: &RenderTarget,
        format: wgpu::TextureFormat,
        view: &View,
    ) -> Result<()> {
        self.render_view_oriented(encoder, target, format, view, true)
    }

    fn render_view_oriented(
        &mut self,
        encoder: &mut wgpu::CommandEncoder,
        target: &RenderTarget,
        format: wgpu::TextureFormat,
        view: &View,
        bottom_up: bool,
    ) -> Result<()> {
        let ctx = "render: render_view_as";
        if !is_supported_target(format) {
            return Err(Error::invalid(
                ctx,
                format!("cannot draw into {format:?} (RGBA8/BGRA8, sRGB or not, or Rgba16Float)"),
            ));
        }
        if let Some([x, y, w, h]) = target.viewport {
            let inside = x >= 0.0
                && y >= 0.0
                && w > 0.0
                && h > 0.0
                && x + w <= target.width as f32
                && y + h <= target.height as f32;
            if !inside {
                return Err(Error::invalid(
                    ctx,
                    format!(
                        "viewport {x},{y} {w}×{h} outside the {}×{} target",
                        target.width, target.height
                    ),
                ));
            }
        }
        let set = self.pipelines.index_for(&self.device, format);
        // Float targets hold linear values, like sRGB ones after decoding.
        let linear_target = format.is_srgb() || format == wgpu::TextureFormat::Rgba16Float;
        self.draw(encoder, target, set, linear_target, view, bottom_up);
        Ok(())
    }

    fn draw(
        &mut self,
        encoder: &mut wgpu::CommandEncoder,
        target: &RenderTarget,
        set: usize,
        linear_target: bool,
        view: &View,
        bottom_up: bool,
    ) {
        if target.width == 0 || target.height == 0 {
            return;
        }
        let flipped;
        let view = if bottom_up {
            flipped = View {
                clip_from_view: Mat4::from_scale(Vec3::new(1.0, -1.0, 1.0)) * view.clip_from_view,
                ..*view
            };
            &flipped
        } else {
            view
        };
        let [vx, vy, vw, vh] =
            target
                .viewport
                .unwrap_or([0.0, 0.0, target.width as f32, target.height as f32]);
        let slot = self.next_slot % VIEW_SLOTS;
        self.next_slot += 1;
        let vu = ViewUniforms {
            clip_from_world: view.clip_from_world().to_cols_array_2d(),
            eye_ws: [view.eye_ws.x, view.eye_ws.y, view.eye_ws.z, 1.0],
            viewport: [
                vw,
                vh,
                self.settings.line_width_px,
                if linear_target { 0.0 } else { 1.0 },
            ],
        };
        let offset = slot * VIEW_SLOT_STRIDE;
        self.queue
            .write_buffer(&self.view_buffer, offset, bytemuck::bytes_of(&vu));
        self.queue.write_buffer(
            &self.scene_buffer,
            0,
            bytemuck::bytes_of(&self.scene_uniforms()),
        );
        // Blended meshes, back to front from this eye.
        self.blend_draws.clear();
        self.blend_centres.clear();
        for (ai, a) in self.avatars.iter().enumerate() {
            let Some(a) = a.as_ref().filter(|a| a.visible) else {
                continue;
            };
            for (mi, m) in a.meshes.iter().enumerate() {
                if a.materials[m.material].input.alpha_mode == AlphaMode::Blend {
                    self.blend_draws.push((ai, mi));
                    self.blend_centres.push(m.centre_ws);
                }
            }
        }
        sort::back_to_front(view.eye_ws, &self.blend_centres, &mut self.blend_order);
        let depth = self.depth_view(target.width, target.height);
        let bg = self.settings.background;
        let clear = if linear_target {
            bg
        } else {
            bg.map(srgb_encode)
        };
        let p = self.pipelines.set(set);
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("selftouch scene"),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view: target.color,
                depth_slice: None,
                resolve_target: None,
                ops: wgpu::Operations {
                    load: if target.clear {
                        wgpu::LoadOp::Clear(wgpu::Color {
                            r: clear[0] as f64,
                            g: clear[1] as f64,
                            b: clear[2] as f64,
                            a: 1.0,
                        })
                    } else {
                        wgpu::LoadOp::Load
                    },
                    store: wgpu::StoreOp::Store,
                },
            })],
            depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                view: &depth,
                depth_ops: Some(wgpu::Operations {
                    load: wgpu::LoadOp::Clear(1.0),
                    store: wgpu::StoreOp::Discard,
                }),
                stencil_ops: None,
            }),
            timestamp_writes: None,
            occlusion_query_set: None,
            multiview_mask: None,
        });
        pass.set_viewport(vx, vy, vw, vh, 0.0, 1.0);
        pass.set_bind_group(0, &self.frame_bind_group, &[offset as u32]);
        if self.settings.floor {
            pass.set_pipeline(&p.floor);
            pass.draw(0..6, 0..1);
        }
        let draw_mesh = |pass: &mut wgpu::RenderPass, a: &GpuAvatar, m: &GpuMesh| {
            let mat = &a.materials[m.material];
            let blend = mat.input.alpha_mode == AlphaMode::Blend;
            let cw = a.mirrored != bottom_up;
            pass.set_pipeline(
                &p.mesh
                    [mat.input.double_sided as usize | (blend as usize) << 1 | (cw as usize) << 2],
            );
            pass.set_bind_group(1, &a.bind_groups[m.palette], &[]);
            pass.set_bind_group(2, &mat.bind_group, &[]);
            pass.set_vertex_buffer(0, m.vertices.slice(..));
            pass.set_index_buffer(m.indices.slice(..), wgpu::IndexFormat::Uint32);
            pass.draw_indexed(0..m.index_count, 0, 0..1);
        };
        for a in self.avatars.iter().flatten().filter(|a| a.visible) {
            for m in &a.meshes {
                if a.materials[m.material].input.alpha_mode != AlphaMode::Blend {
                    draw_mesh(&mut pass, a, m);
                }
            }
        }
        for &k in &self.blend_order {
            let (ai, mi) = self.blend_draws[k];
            if let Some(a) = &self.avatars[ai] {
                draw_mesh(&mut pass, a, &a.meshes[mi]);
            }
        }
        if let (Some((buffer, _)), true) = (&self.surface_buffer, self.surface_count > 0) {
            pass.set_pipeline(&p.surface[self.surface_depth_test as usize]);
            pass.set_vertex_buffer(0, buffer.slice(..));
            pass.draw(0..self.surface_count, 0..1);
        }
        if let (Some((buffer, _)), true) = (&self.overlay_buffer, self.overlay_count > 0) {
            pass.set_pipeline(&p.overlay);
            pass.set_vertex_buffer(0, buffer.slice(..));
            pass.draw(0..self.overlay_count, 0..1);
        }
    }
}
