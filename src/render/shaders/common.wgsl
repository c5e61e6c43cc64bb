// Shared declarations (prepended to each shader by the renderer).
// Layouts mirror src/render/uniforms.rs (vec4/mat4 members only).

struct ViewUniforms {
    clip_from_world: mat4x4<f32>,
    eye_ws: vec4<f32>,
    // width px, height px, line width px, 1 = encode sRGB in the shader
    viewport: vec4<f32>,
};

struct SceneUniforms {
    light_dir: vec4<f32>,
    light_color: vec4<f32>,
    sky_color: vec4<f32>,
    ground_color: vec4<f32>,
    // checker size m, blob count, fade start m, fade end m
    floor: vec4<f32>,
    background: vec4<f32>,
    blobs: array<vec4<f32>, 64>,
};

@group(0) @binding(0) var<uniform> u_view: ViewUniforms;
@group(0) @binding(1) var<uniform> u_scene: SceneUniforms;

// Linear → sRGB transfer (IEC 61966-2-1), per channel.
fn linear_to_srgb(c: vec3<f32>) -> vec3<f32> {
    let lo = c * 12.92;
    let hi = 1.055 * pow(max(c, vec3<f32>(0.0)), vec3<f32>(1.0 / 2.4)) - 0.055;
    return select(hi, lo, c <= vec3<f32>(0.0031308));
}

// The colour written to the target: for an sRGB target the hardware encodes,
// otherwise (Rgba8Unorm WebGPU canvas) the shader does.
fn output_color(linear: vec4<f32>) -> vec4<f32> {
    if (u_view.viewport.w > 0.5) {
        return vec4<f32>(linear_to_srgb(clamp(linear.rgb, vec3<f32>(0.0), vec3<f32>(1.0))), linear.a);
    }
    return linear;
}

// Hemispheric ambient plus one Lambert directional light, with an optional
// toon step (sharpness 0 = plain Lambert).
fn shade(n: vec3<f32>, toon: f32) -> vec3<f32> {
    let hemi = mix(u_scene.ground_color.rgb, u_scene.sky_color.rgb, 0.5 + 0.5 * n.y);
    var ndl = max(dot(n, u_scene.light_dir.xyz), 0.0);
    if (toon > 0.0) {
        ndl = mix(ndl, smoothstep(0.0, 0.15, ndl), toon);
    }
    return hemi + u_scene.light_color.rgb * ndl;
}
