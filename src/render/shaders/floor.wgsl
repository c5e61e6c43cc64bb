// The floor at y = 0: a checker fading into the background, lit like the
// avatars, darkened by soft contact-shadow blobs. Prepended with common.wgsl.

struct VertexOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) pos_ws: vec3<f32>,
};

@vertex
fn vs_main(@builtin(vertex_index) i: u32) -> VertexOut {
    // Two triangles spanning ±extent metres in x and z.
    var corners = array<vec2<f32>, 6>(
        vec2<f32>(-1.0, -1.0), vec2<f32>(1.0, 1.0), vec2<f32>(1.0, -1.0),
        vec2<f32>(-1.0, -1.0), vec2<f32>(-1.0, 1.0), vec2<f32>(1.0, 1.0),
    );
    let extent = u_scene.floor.w;
    let c = corners[i] * extent;
    var out: VertexOut;
    out.pos_ws = vec3<f32>(c.x, 0.0, c.y);
    out.clip = u_view.clip_from_world * vec4<f32>(out.pos_ws, 1.0);
    return out;
}

@fragment
fn fs_main(in: VertexOut) -> @location(0) vec4<f32> {
    let size = u_scene.floor.x;
    let cell = floor(in.pos_ws.xz / size);
    let odd = abs(cell.x + cell.y) % 2.0;
    var albedo = mix(vec3<f32>(0.46), vec3<f32>(0.36), odd);
    var shadow = 0.0;
    let count = u32(u_scene.floor.y);
    for (var k = 0u; k < count; k = k + 1u) {
        let b = u_scene.blobs[k];
        let d = length(in.pos_ws.xz - b.xy) / max(b.z, 1e-4);
        // Gaussian falloff, cut at 2.5 radii.
        shadow = max(shadow, b.w * exp(-2.0 * d * d) * step(d, 2.5));
    }
    let lit = albedo * shade(vec3<f32>(0.0, 1.0, 0.0), 0.0) * (1.0 - 0.75 * shadow);
    let r = length(in.pos_ws.xz);
    let fade = smoothstep(u_scene.floor.z, u_scene.floor.w, r);
    return output_color(vec4<f32>(mix(lit, u_scene.background.rgb, fade), 1.0));
}
