//! Bind group layouts, pipelines and shader modules (set-up code).

use super::input::MeshVertex;
use super::overlay::OverlayVertex;
use super::uniforms::{
    AvatarUniforms, JointUniforms, MaterialUniforms, SceneUniforms, ViewUniforms,
};

/// Depth format of the renderer's own depth buffer (available on WebGL2).
pub const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth24Plus;

const COMMON: &str = include_str!("shaders/common.wgsl");

/// Bind group layouts and shader modules (format-independent), and one
/// [`TargetPipelines`] per colour format drawn to so far.
pub(crate) struct Pipelines {
    pub frame_layout: wgpu::BindGroupLayout,
    pub avatar_layout: wgpu::BindGroupLayout,
    pub material_layout: wgpu::BindGroupLayout,
    mesh_layout: wgpu::PipelineLayout,
    frame_only: wgpu::PipelineLayout,
    mesh_module: wgpu::ShaderModule,
    floor_module: wgpu::ShaderModule,
    overlay_module: wgpu::ShaderModule,
    sets: Vec<TargetPipelines>,
}

/// The render pipelines for one colour format.
pub(crate) struct TargetPipelines {
    pub format: wgpu::TextureFormat,
    /// Indexed by `double_sided as usize | (blend as usize) << 1`.
    /// Bit 2: front faces wind clockwise (a mirrored avatar, or a
    /// bottom-up GL target; both together cancel).
    pub mesh: [wgpu::RenderPipeline; 8],
    pub floor: wgpu::RenderPipeline,
    /// Points and lines, over everything.
    pub overlay: wgpu::RenderPipeline,
    /// Translucent surfaces: `[0]` over everything, `[1]` depth-tested.
    pub surface: [wgpu::RenderPipeline; 2],
}

/// Whether the renderer can draw into colour targets of `format`: an
/// 8-bit-per-channel RGBA/BGRA format (sRGB or not) or `Rgba16Float`, all
/// blendable and renderable on WebGL2-level devices.
pub fn is_supported_target(format: wgpu::TextureFormat) -> bool {
    use wgpu::TextureFormat as F;
    matches!(
        format,
        F::Rgba8Unorm | F::Rgba8UnormSrgb | F::Bgra8Unorm | F::Bgra8UnormSrgb | F::Rgba16Float
    )
}

fn uniform_entry(
    binding: u32,
    visibility: wgpu::ShaderStages,
    size: usize,
    dynamic: bool,
) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility,
        ty: wgpu::BindingType::Buffer {
            ty: wgpu::BufferBindingType::Uniform,
            has_dynamic_offset: dynamic,
            min_binding_size: wgpu::BufferSize::new(size as u64),
        },
        count: None,
    }
}

fn module(device: &wgpu::Device, label: &str, source: &str) -> wgpu::ShaderModule {
    let full = format!("{COMMON}\n{source}");
    device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some(label),
        source: wgpu::ShaderSource::Wgsl(full.into()),
    })
}

fn alpha_blend() -> wgpu::BlendState {
    wgpu::BlendState::ALPHA_BLENDING
}

impl Pipelines {
    pub fn new(device: &wgpu::Device, format: wgpu::TextureFormat) -> Self {
        use std::mem::size_of;
        use wgpu::ShaderStages as S;
        let vf = S::VERTEX | S::FRAGMENT;
        let frame_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("selftouch frame"),
            entries: &[
                uniform_entry(0, vf, size_of::<ViewUniforms>(), true),
                uniform_entry(1, vf, size_of::<SceneUniforms>(), false),
            ],
        });
        let avatar_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("selftouch avatar"),
            entries: &[
                uniform_entry(0, vf, size_of::<AvatarUniforms>(), false),
                uniform_entry(1, S::VERTEX, size_of::<JointUniforms>(), false),
            ],
        });
        let material_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("selftouch material"),
            entries: &[
                uniform_entry(0, S::FRAGMENT, size_of::<MaterialUniforms>(), false),
                wgpu::BindGroupLayoutEntry {
                    binding: 1,
                    visibility: S::FRAGMENT,
                    ty: wgpu::BindingType::Texture {
                        sample_type: wgpu::TextureSampleType::Float { filterable: true },
                        view_dimension: wgpu::TextureViewDimension::D2,
                        multisampled: false,
                    },
                    count: None,
                },
                wgpu::BindGroupLayoutEntry {
                    binding: 2,
                    visibility: S::FRAGMENT,
                    ty: wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Filtering),
                    count: None,
                },
            ],
        });
        let mesh_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("selftouch mesh"),
            bind_group_layouts: &[
                Some(&frame_layout),
                Some(&avatar_layout),
                Some(&material_layout),
            ],
            immediate_size: 0,
        });
        let frame_only = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("selftouch frame only"),
            bind_group_layouts: &[Some(&frame_layout)],
            immediate_size: 0,
        });
        let mesh_module = module(
            device,
            "selftouch mesh.wgsl",
            include_str!("shaders/mesh.wgsl"),
        );
        let floor_module = module(
            device,
            "selftouch floor.wgsl",
            include_str!("shaders/floor.wgsl"),
        );
        let overlay_module = module(
            device,
            "selftouch overlay.wgsl",
            include_str!("shaders/overlay.wgsl"),
        );
        let mut p = Self {
            frame_layout,
            avatar_layout,
            material_layout,
            mesh_layout,
            frame_only,
            mesh_module,
            floor_module,
            overlay_module,
            sets: Vec::new(),
        };
        p.index_for(device, format);
        p
    }

    /// Index into `sets` of the pipelines for `format`, created on first use.
    pub fn index_for(&mut self, device: &wgpu::Device, format: wgpu::TextureFormat) -> usize {
        if let Some(i) = self.sets.iter().position(|s| s.format == format) {
            return i;
        }
        let set = self.build(device, format);
        self.sets.push(set);
        self.sets.len() - 1
    }

    /// The pipelines at an index returned by [`Pipelines::index_for`].
    pub fn set(&self, index: usize) -> &TargetPipelines {
        &self.sets[index]
    }

    fn build(&self, device: &wgpu::Device, format: wgpu::TextureFormat) -> TargetPipelines {
        use std::mem::{offset_of, size_of};
        let mesh_attrs = wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3, 2 => Float32x2, 3 => Uint16x4, 4 => Float32x4];
        // Explicit offsets: `OverlayVertex` pads 4 bytes before `color` (at
        // 32), which `vertex_attr_array!` (packed offsets) would miss.
        let attr =
            |location: u32, format: wgpu::VertexFormat, offset: usize| wgpu::VertexAttribute {
                format,
                offset: offset as u64,
                shader_location: location,
            };
        let overlay_attrs = [
            attr(
                0,
                wgpu::VertexFormat::Float32x3,
                offset_of!(OverlayVertex, position),
            ),
            attr(
                1,
                wgpu::VertexFormat::Float32,
                offset_of!(OverlayVertex, side),
            ),
            attr(
                2,
                wgpu::VertexFormat::Float32x3,
                offset_of!(OverlayVertex, other),
            ),
            attr(
                3,
                wgpu::VertexFormat::Float32x4,
                offset_of!(OverlayVertex, color),
            ),
        ];
        let depth = |write: bool, compare: wgpu::CompareFunction| {
            Some(wgpu::DepthStencilState {
                format: DEPTH_FORMAT,
                depth_write_enabled: Some(write),
                depth_compare: Some(compare),
                stencil: wgpu::StencilState::default(),
                bias: wgpu::DepthBiasState::default(),
            })
        };
        let make = |label: &str,
                    layout: &wgpu::PipelineLayout,
                    module: &wgpu::ShaderModule,
                    buffers: &[Option<wgpu::VertexBufferLayout>],
                    cull: Option<wgpu::Face>,
                    front_face: wgpu::FrontFace,
                    blend: Option<wgpu::BlendState>,
                    depth_stencil: Option<wgpu::DepthStencilState>| {
            device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                label: Some(label),
                layout: Some(layout),
                vertex: wgpu::VertexState {
                    module,
                    entry_point: Some("vs_main"),
                    compilation_options: Default::default(),
                    buffers,
                },
                primitive: wgpu::PrimitiveState {
                    cull_mode: cull,
                    front_face,
                    ..Default::default()
                },
                depth_stencil,
                multisample: wgpu::MultisampleState::default(),
                fragment: Some(wgpu::FragmentState {
                    module,
                    entry_point: Some("fs_main"),
                    compilation_options: Default::default(),
                    targets: &[Some(wgpu::ColorTargetState {
                        format,
                        blend,
                        write_mask: wgpu::ColorWrites::ALL,
                    })],
                }),
                multiview_mask: None,
                cache: None,
            })
        };
        let mesh_buffers = [Some(wgpu::VertexBufferLayout {
            array_stride: size_of::<MeshVertex>() as u64,
            step_mode: wgpu::VertexStepMode::Vertex,
            attributes: &mesh_attrs,
        })];
        let mesh = [0usize, 1, 2, 3, 4, 5, 6, 7].map(|k| {
            let (double_sided, blend, cw) = (k & 1 == 1, k & 2 == 2, k & 4 == 4);
            make(
                "selftouch mesh",
                &self.mesh_layout,
                &self.mesh_module,
                &mesh_buffers,
                (!double_sided).then_some(wgpu::Face::Back),
                if cw {
                    wgpu::FrontFace::Cw
                } else {
                    wgpu::FrontFace::Ccw
                },
                blend.then(alpha_blend),
                depth(!blend, wgpu::CompareFunction::Less),
            )
        });
        let floor = make(
            "selftouch floor",
            &self.frame_only,
            &self.floor_module,
            &[],
            None,
            wgpu::FrontFace::Ccw,
            None,
            depth(true, wgpu::CompareFunction::Less),
        );
        let overlay_buffers = [Some(wgpu::VertexBufferLayout {
            array_stride: size_of::<OverlayVertex>() as u64,
            step_mode: wgpu::VertexStepMode::Vertex,
            attributes: &overlay_attrs,
        })];
        let overlay = make(
            "selftouch overlay",
            &self.frame_only,
            &self.overlay_module,
            &overlay_buffers,
            None,
            wgpu::FrontFace::Ccw,
            Some(alpha_blend()),
            depth(false, wgpu::CompareFunction::Always),
        );
        let surface = [
            wgpu::CompareFunction::Always,
            wgpu::CompareFunction::LessEqual,
        ]
        .map(|compare| {
            make(
                "selftouch overlay surface",
                &self.frame_only,
                &self.overlay_module,
                &overlay_buffers,
                None,
                wgpu::FrontFace::Ccw,
                Some(alpha_blend()),
                depth(false, compare),
            )
        });
        TargetPipelines {
            format,
            mesh,
            floor,
            overlay,
            surface,
        }
    }
}
