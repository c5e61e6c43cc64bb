// Overlay points (solid octahedra) and lines (quads of constant pixel
// width, expanded here from both endpoints). Prepended with common.wgsl.

struct VertexIn {
    @location(0) position: vec3<f32>,
    @location(1) side: f32,
    @location(2) other: vec3<f32>,
    @location(3) color: vec4<f32>,
};

struct VertexOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) color: vec4<f32>,
};

@vertex
fn vs_main(v: VertexIn) -> VertexOut {
    var out: VertexOut;
    out.color = v.color;
    var clip = u_view.clip_from_world * vec4<f32>(v.position, 1.0);
    if (v.side != 0.0) {
        let other = u_view.clip_from_world * vec4<f32>(v.other, 1.0);
        let size = u_view.viewport.xy;
        // Screen-space direction in pixels; endpoints behind the eye are
        // clamped to a small positive w (such lines are approximate).
        let a = clip.xy / max(clip.w, 1e-4) * size;
        let b = other.xy / max(other.w, 1e-4) * size;
        var dir = b - a;
        if (dot(dir, dir) < 1e-12) {
            dir = vec2<f32>(1.0, 0.0);
        }
        dir = normalize(dir);
        let normal = vec2<f32>(-dir.y, dir.x);
        // Half the line width in pixels → NDC (2 / size per pixel), times w.
        let offset = normal * v.side * u_view.viewport.z / size;
        clip = vec4<f32>(clip.xy + offset * clip.w, clip.zw);
    }
    out.clip = clip;
    return out;
}

@fragment
fn fs_main(in: VertexOut) -> @location(0) vec4<f32> {
    return output_color(in.color);
}
