//! Shader checks without a GPU: every WGSL module parses, validates, and
//! translates to GLSL ES 3.00 for WebGL2 (what wgpu's GL backend does in the
//! browser), and naga's own layout of each uniform struct has the size of
//! the Rust struct it mirrors. Native-only because `wgpu::naga` is only
//! re-exported with wgpu-core (declared next to `offscreen` in `mod.rs`).

use wgpu::naga;

use super::uniforms::{
    AvatarUniforms, JointUniforms, MaterialUniforms, SceneUniforms, ViewUniforms,
};

const COMMON: &str = include_str!("shaders/common.wgsl");
const SHADERS: [(&str, &str); 3] = [
    ("mesh", include_str!("shaders/mesh.wgsl")),
    ("floor", include_str!("shaders/floor.wgsl")),
    ("overlay", include_str!("shaders/overlay.wgsl")),
];

fn parse(name: &str, src: &str) -> (naga::Module, naga::valid::ModuleInfo) {
    let full = format!("{COMMON}\n{src}");
    let module = naga::front::wgsl::parse_str(&full)
        .unwrap_or_else(|e| panic!("{name}.wgsl: {}", e.emit_to_string(&full)));
    // WebGL2-level capabilities: none beyond the core.
    let info = naga::valid::Validator::new(
        naga::valid::ValidationFlags::all(),
        naga::valid::Capabilities::empty(),
    )
    .validate(&module)
    .unwrap_or_else(|e| panic!("{name}.wgsl invalid: {}", e.emit_to_string(&full)));
    (module, info)
}

#[test]
fn shaders_translate_to_glsl_es_300() {
    for (name, src) in SHADERS {
        let (module, info) = parse(name, src);
        for (stage, entry) in [
            (naga::ShaderStage::Vertex, "vs_main"),
            (naga::ShaderStage::Fragment, "fs_main"),
        ] {
            let options = naga::back::glsl::Options {
                version: naga::back::glsl::Version::Embedded {
                    version: 300,
                    is_webgl: true,
                },
                ..Default::default()
            };
            let pipeline = naga::back::glsl::PipelineOptions {
                shader_stage: stage,
                entry_point: entry.into(),
                multiview: None,
            };
            let mut out = String::new();
            let mut w = naga::back::glsl::Writer::new(
                &mut out,
                &module,
                &info,
                &options,
                &pipeline,
                Default::default(),
            )
            .unwrap_or_else(|e| panic!("{name}.wgsl {entry}: {e}"));
            w.write()
                .unwrap_or_else(|e| panic!("{name}.wgsl {entry}: {e}"));
            assert!(out.starts_with("#version 300 es"), "{name} {entry}");
            // WebGL2 has no storage buffers.
            assert!(
                !out.contains("buffer "),
                "{name} {entry} uses a storage buffer"
            );
        }
    }
}

#[test]
fn naga_layouts_equal_rust_sizes() {
    use std::mem::size_of;
    let expect = [
        ("ViewUniforms", size_of::<ViewUniforms>()),
        ("SceneUniforms", size_of::<SceneUniforms>()),
        ("AvatarUniforms", size_of::<AvatarUniforms>()),
        ("JointUniforms", size_of::<JointUniforms>()),
        ("MaterialUniforms", size_of::<MaterialUniforms>()),
    ];
    let mut found = 0;
    for (name, src) in SHADERS {
        let (module, _) = parse(name, src);
        let mut layouter = naga::proc::Layouter::default();
        layouter.update(module.to_ctx()).unwrap();
        for (handle, ty) in module.types.iter() {
            if let Some((sname, size)) = expect.iter().find(|(n, _)| ty.name.as_deref() == Some(*n))
            {
                assert_eq!(
                    layouter[handle].size as usize, *size,
                    "{sname} in {name}.wgsl"
                );
                found += 1;
            }
        }
    }
    // View and Scene appear in all three modules, the others in mesh only.
    assert_eq!(found, 2 * 3 + 3);
}
