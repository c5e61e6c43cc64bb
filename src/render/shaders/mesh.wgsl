// Skinned, lit avatar meshes. Prepended with common.wgsl.

struct AvatarUniforms {
    world_from_model: mat4x4<f32>,
    tint: vec4<f32>,
};

// 256 joints × 3 rows of the affine skin matrix = 12 KiB (< 16 KiB WebGL2 block).
struct JointUniforms {
    rows: array<vec4<f32>, 768>,
};

struct MaterialUniforms {
    base_color: vec4<f32>,
    // alpha cutoff (<0: none), double-sided, MToon toony (<0: not MToon), MToon shift
    params: vec4<f32>,
    // MToon shade colour (linear rgb), unused
    shade: vec4<f32>,
};

@group(1) @binding(0) var<uniform> u_avatar: AvatarUniforms;
@group(1) @binding(1) var<uniform> u_joints: JointUniforms;
@group(2) @binding(0) var<uniform> u_material: MaterialUniforms;
@group(2) @binding(1) var t_base: texture_2d<f32>;
@group(2) @binding(2) var s_base: sampler;

struct VertexIn {
    @location(0) position: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) uv: vec2<f32>,
    @location(3) joints: vec4<u32>,
    @location(4) weights: vec4<f32>,
};

struct VertexOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) normal_ws: vec3<f32>,
    @location(1) uv: vec2<f32>,
};

// Weighted sum of the three rows of the joints' skin matrices.
fn add_joint(acc: ptr<function, array<vec4<f32>, 3>>, j: u32, w: f32) {
    let b = j * 3u;
    (*acc)[0] += w * u_joints.rows[b];
    (*acc)[1] += w * u_joints.rows[b + 1u];
    (*acc)[2] += w * u_joints.rows[b + 2u];
}

@vertex
fn vs_main(v: VertexIn) -> VertexOut {
    var m: array<vec4<f32>, 3>;
    m[0] = vec4<f32>(0.0);
    m[1] = vec4<f32>(0.0);
    m[2] = vec4<f32>(0.0);
    let wsum = v.weights.x + v.weights.y + v.weights.z + v.weights.w;
    if (wsum > 0.0) {
        add_joint(&m, v.joints.x, v.weights.x);
        add_joint(&m, v.joints.y, v.weights.y);
        add_joint(&m, v.joints.z, v.weights.z);
        add_joint(&m, v.joints.w, v.weights.w);
    } else {
        // Static mesh: identity.
        m[0] = vec4<f32>(1.0, 0.0, 0.0, 0.0);
        m[1] = vec4<f32>(0.0, 1.0, 0.0, 0.0);
        m[2] = vec4<f32>(0.0, 0.0, 1.0, 0.0);
    }
    let p = vec4<f32>(v.position, 1.0);
    let skinned = vec3<f32>(dot(m[0], p), dot(m[1], p), dot(m[2], p));
    let n0 = vec4<f32>(v.normal, 0.0);
    // Linear part applied to the normal: exact for rotations and uniform scale.
    let n_ms = vec3<f32>(dot(m[0], n0), dot(m[1], n0), dot(m[2], n0));
    let world = u_avatar.world_from_model * vec4<f32>(skinned, 1.0);
    var out: VertexOut;
    out.clip = u_view.clip_from_world * world;
    out.normal_ws = (u_avatar.world_from_model * vec4<f32>(n_ms, 0.0)).xyz;
    out.uv = v.uv;
    return out;
}

@fragment
fn fs_main(in: VertexOut, @builtin(front_facing) front: bool) -> @location(0) vec4<f32> {
    let tex = textureSample(t_base, s_base, in.uv);
    let base = u_material.base_color * tex;
    if (u_material.params.x >= 0.0 && base.a < u_material.params.x) {
        discard;
    }
    var n = normalize(in.normal_ws);
    if (!front && u_material.params.y > 0.5) {
        n = -n;
    }
    let rgb = mix(base.rgb, u_avatar.tint.rgb, u_avatar.tint.a);
    let toony = u_material.params.z;
    if (toony >= 0.0) {
        // MToon 1.0 lighting: shading = linearstep(−1 + toony, 1 − toony,
        // n·l + shift); colour = mix(shade, lit, shading) · light, plus the
        // hemispheric ambient on the lit colour (MToon's GI term, simplified).
        let lo = -1.0 + toony;
        let width = max(2.0 - 2.0 * toony, 1e-4);
        let s = clamp((dot(n, u_scene.light_dir.xyz) + u_material.params.w - lo) / width, 0.0, 1.0);
        let shade_rgb = mix(u_material.shade.rgb * tex.rgb,
                            u_avatar.tint.rgb, u_avatar.tint.a);
        let hemi = mix(u_scene.ground_color.rgb, u_scene.sky_color.rgb, 0.5 + 0.5 * n.y);
        let lit = mix(shade_rgb, rgb, s) * u_scene.light_color.rgb + rgb * hemi;
        return output_color(vec4<f32>(lit, base.a));
    }
    return output_color(vec4<f32>(rgb * shade(n, u_scene.light_color.w), base.a));
}
