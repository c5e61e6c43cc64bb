//! [`Overlays`]: points, lines and translucent surfaces drawn over the scene
//! (coarse surface elements, targets, retro-projection vectors, contacts…;
//! the callers choose colours and meaning, see [`contact_color`]), and the
//! pure geometry building behind them. Plain positions and colours only: the
//! renderer knows nothing of the solver's types.
//!
//! Surfaces (triangles, capsules, spheres) are flat-shaded translucent
//! triangles, drawn after the avatars without writing depth: over everything
//! (X-ray, the default) or hidden behind the bodies
//! ([`Overlays::surface_depth_test`]).
//!
//! Points become small octahedra of the given radius (world metres, so they
//! scale with distance like the body does); lines become camera-facing quads
//! of constant pixel width, expanded in the vertex shader from both endpoints
//! (so the geometry does not depend on the camera and several views can share
//! it). Overlays are drawn after the scene with depth test off: always
//! visible, like an X-ray.

use glam::Vec3;

/// What to draw on top of the scene (world space, metres, linear RGBA).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Overlays {
    /// Points: centre, radius (metres), colour.
    pub points: Vec<(Vec3, f32, [f32; 4])>,
    /// Line segments: from, to, colour.
    pub lines: Vec<(Vec3, Vec3, [f32; 4])>,
    /// Translucent triangles: corners (world, metres) and colour (alpha =
    /// opacity). Built by the `add_*_surface` helpers or directly.
    pub surfaces: Vec<([Vec3; 3], [f32; 4])>,
    /// `false` (default): surfaces show through the bodies (X-ray); `true`:
    /// opaque geometry in front hides them.
    pub surface_depth_test: bool,
}

/// Distance up to which a contact counts as touching and is lit, metres (1 cm).
pub const CONTACT_LIT_M: f32 = 0.01;
/// Colour of a penetrating contact or element (distance < 0), linear RGBA.
pub const PENETRATION_RGBA: [f32; 4] = [1.0, 0.08, 0.08, 1.0];
/// Colour of a touching contact (0 ≤ distance ≤ [`CONTACT_LIT_M`]), linear RGBA.
pub const CONTACT_RGBA: [f32; 4] = [0.15, 1.0, 0.3, 1.0];
/// Colour of a distant pair (distance ≥ [`CONTACT_FAR_M`]), linear RGBA.
pub const FAR_RGBA: [f32; 4] = [0.45, 0.5, 0.6, 0.5];
/// Distance from which a pair is drawn in [`FAR_RGBA`], metres (10 cm).
pub const CONTACT_FAR_M: f32 = 0.10;

/// Colour for a signed distance `distance_m` (metres; negative = one
/// surface inside the other): [`PENETRATION_RGBA`] below 0, [`CONTACT_RGBA`]
/// from 0 to [`CONTACT_LIT_M`] inclusive (lit), then a linear fade from amber
/// `[1, 0.7, 0.1, 1]` just above 1 cm to [`FAR_RGBA`] at [`CONTACT_FAR_M`] and
/// beyond. A NaN distance gives [`FAR_RGBA`].
pub fn contact_color(distance_m: f32) -> [f32; 4] {
    const NEAR: [f32; 4] = [1.0, 0.7, 0.1, 1.0];
    if distance_m < 0.0 {
        PENETRATION_RGBA
    } else if distance_m <= CONTACT_LIT_M {
        CONTACT_RGBA
    } else if distance_m < CONTACT_FAR_M {
        let t = (distance_m - CONTACT_LIT_M) / (CONTACT_FAR_M - CONTACT_LIT_M);
        [0, 1, 2, 3].map(|k| NEAR[k] + t * (FAR_RGBA[k] - NEAR[k]))
    } else {
        FAR_RGBA
    }
}

/// Profile of a swept sphere (sphere or capsule) around its axis: rings of
/// `(which end: 0 = a, 1 = b, axial offset in radii, ring radius in radii)`,
/// from the pole beyond `a` to the pole beyond `b`. `rings_per_cap` ≥ 2.
fn swept_profile(rings_per_cap: usize, two_ends: bool) -> Vec<(usize, f32, f32)> {
    let half_pi = std::f32::consts::FRAC_PI_2;
    let mut out = Vec::with_capacity(2 * rings_per_cap + 2);
    for k in 0..=rings_per_cap {
        // −π/2 (pole) … 0 (equator) at end a.
        let t = -half_pi + half_pi * k as f32 / rings_per_cap as f32;
        out.push((0, t.sin(), t.cos()));
    }
    let start = if two_ends { 0 } else { 1 };
    for k in start..=rings_per_cap {
        let t = half_pi * k as f32 / rings_per_cap as f32;
        out.push((if two_ends { 1 } else { 0 }, t.sin(), t.cos()));
    }
    out
}

impl Overlays {
    /// Removes every point, line and surface (keeps the allocations and
    /// `surface_depth_test`).
    pub fn clear(&mut self) {
        self.points.clear();
        self.lines.clear();
        self.surfaces.clear();
    }

    /// Adds a translucent triangle `a b c`.
    pub fn add_triangle_surface(&mut self, a: Vec3, b: Vec3, c: Vec3, rgba: [f32; 4]) {
        self.surfaces.push(([a, b, c], rgba));
    }

    /// Adds a translucent capsule of axis `a`–`b` and `radius` metres:
    /// `segments` quads around (clamped to 4..=64), `segments / 4` (≥ 2)
    /// rings per cap. Every vertex lies at `radius` from the segment `a b`.
    pub fn add_capsule_surface(
        &mut self,
        a: Vec3,
        b: Vec3,
        radius: f32,
        rgba: [f32; 4],
        segments: usize,
    ) {
        self.add_swept(a, b, radius, rgba, segments, true);
    }

    /// Adds a translucent sphere of centre `c` and `radius` metres
    /// (`segments` around, clamped to 4..=64, and `segments / 2` bands).
    pub fn add_sphere_surface(&mut self, c: Vec3, radius: f32, rgba: [f32; 4], segments: usize) {
        self.add_swept(c, c, radius, rgba, segments, false);
    }

    fn add_swept(
        &mut self,
        a: Vec3,
        b: Vec3,
        radius: f32,
        rgba: [f32; 4],
        segments: usize,
        two_ends: bool,
    ) {
        let n = segments.clamp(4, 64);
        let axis = (b - a).try_normalize().unwrap_or(Vec3::Y);
        let (u, v) = axis.any_orthonormal_pair();
        let profile = swept_profile((n / 4).max(2), two_ends);
        let point = |ring: usize, k: usize| {
            let (end, along, r) = profile[ring];
            let t = std::f32::consts::TAU * (k % n) as f32 / n as f32;
            let c = if end == 0 { a } else { b };
            c + radius * (along * axis + r * (t.cos() * u + t.sin() * v))
        };
        for ring in 0..profile.len() - 1 {
            for k in 0..n {
                let (p00, p01) = (point(ring, k), point(ring, k + 1));
                let (p10, p11) = (point(ring + 1, k), point(ring + 1, k + 1));
                // Pole rings have radius 0: skip their zero-area triangle.
                if profile[ring].2 > 1e-6 {
                    self.surfaces.push(([p00, p01, p11], rgba));
                }
                if profile[ring + 1].2 > 1e-6 {
                    self.surfaces.push(([p00, p11, p10], rgba));
                }
            }
        }
    }

    /// Adds a wireframe sphere: three great circles (in the xy, yz and zx
    /// planes) of `segments` edges each (clamped to 4..=64).
    pub fn add_sphere_wireframe(&mut self, c: Vec3, radius: f32, rgba: [f32; 4], segments: usize) {
        let n = segments.clamp(4, 64);
        for (e1, e2) in [(Vec3::X, Vec3::Y), (Vec3::Y, Vec3::Z), (Vec3::Z, Vec3::X)] {
            let p = |k: usize| {
                let t = std::f32::consts::TAU * k as f32 / n as f32;
                c + radius * (t.cos() * e1 + t.sin() * e2)
            };
            for k in 0..n {
                self.lines.push((p(k), p(k + 1), rgba));
            }
        }
    }

    /// Adds an arrow `from → to` (a retro-projection vector): the shaft and
    /// four head strokes of length `head_m` metres (clamped to the shaft's
    /// length) at 30° to the shaft. A zero-length arrow adds nothing.
    pub fn add_arrow(&mut self, from: Vec3, to: Vec3, rgba: [f32; 4], head_m: f32) {
        let d = to - from;
        let len = d.length();
        let Some(dir) = d.try_normalize() else {
            return;
        };
        self.lines.push((from, to, rgba));
        let h = head_m.clamp(0.0, len);
        let (u, v) = dir.any_orthonormal_pair();
        let (sin30, cos30) = (0.5, 0.75f32.sqrt());
        for side in [u, -u, v, -v] {
            self.lines
                .push((to, to - h * (cos30 * dir + sin30 * side), rgba));
        }
    }

    /// Adds the three edges of triangle `a b c`.
    pub fn add_triangle_wireframe(&mut self, a: Vec3, b: Vec3, c: Vec3, rgba: [f32; 4]) {
        self.lines
            .extend([(a, b, rgba), (b, c, rgba), (c, a, rgba)]);
    }

    /// Adds a wireframe capsule of axis `a`–`b` and `radius` metres: a ring
    /// of `segments` edges around each end, four lines along the sides and
    /// two half-circle arcs over each cap (`segments` is clamped to 4..=64).
    pub fn add_capsule_wireframe(
        &mut self,
        a: Vec3,
        b: Vec3,
        radius: f32,
        rgba: [f32; 4],
        segments: usize,
    ) {
        let n = segments.clamp(4, 64);
        let axis = (b - a).try_normalize().unwrap_or(Vec3::Y);
        let (u, v) = axis.any_orthonormal_pair();
        let ring = |c: Vec3, k: usize| {
            let t = std::f32::consts::TAU * k as f32 / n as f32;
            c + radius * (t.cos() * u + t.sin() * v)
        };
        for c in [a, b] {
            for k in 0..n {
                self.lines.push((ring(c, k), ring(c, k + 1), rgba));
            }
        }
        for k in 0..4 {
            let k = k * n / 4;
            self.lines.push((ring(a, k), ring(b, k), rgba));
        }
        // Cap arcs in the planes (axis, u) and (axis, v), bulging away from the other end.
        let half = n / 2;
        for (c, out) in [(a, -axis), (b, axis)] {
            for side in [u, v] {
                for k in 0..half {
                    let arc = |k: usize| {
                        let t = std::f32::consts::PI * k as f32 / half as f32;
                        c + radius * (t.cos() * side + t.sin() * out)
                    };
                    self.lines.push((arc(k), arc(k + 1), rgba));
                }
            }
        }
    }
}

/// One overlay vertex as uploaded (48 bytes, `#[repr(C)]`).
///
/// Solid triangles (points) have `side = 0` and use only `position`. Line
/// vertices have `side = ±1` and `other` the segment's other end: the vertex
/// shader offsets the vertex by half the line width in pixels along the
/// screen-space normal of `position → other`, times `side`.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct OverlayVertex {
    /// World position, metres.
    pub position: [f32; 3],
    /// 0 for solid triangles, ±1 for the two sides of a line quad.
    pub side: f32,
    /// For line vertices, the other end of the segment (world, metres).
    pub other: [f32; 3],
    /// Padding (keeps `color` 16-byte aligned).
    pub _pad: f32,
    /// Linear RGBA.
    pub color: [f32; 4],
}

/// Vertices per point (an octahedron: 8 triangles).
pub const VERTICES_PER_POINT: usize = 24;
/// Vertices per line (a quad: 2 triangles).
pub const VERTICES_PER_LINE: usize = 6;

/// Builds the triangle list of `overlays` into `out` (cleared first; reuse
/// it across frames to avoid allocating). Points with a non-finite centre or
/// a radius ≤ 0 and lines with a non-finite end are skipped.
///
/// Output: [`VERTICES_PER_POINT`] vertices per kept point, then
/// [`VERTICES_PER_LINE`] per kept line. Octahedron faces are shaded by their
/// normal (upper faces brighter) so the points read as solid.
pub fn build_overlay_vertices(overlays: &Overlays, out: &mut Vec<OverlayVertex>) {
    out.clear();
    const DIRS: [Vec3; 6] = [
        Vec3::X,
        Vec3::NEG_X,
        Vec3::Y,
        Vec3::NEG_Y,
        Vec3::Z,
        Vec3::NEG_Z,
    ];
    for &(c, r, rgba) in &overlays.points {
        if !(c.is_finite() && r > 0.0 && r.is_finite()) {
            continue;
        }
        for &sx in &[0usize, 1] {
            for &sy in &[2usize, 3] {
                for &sz in &[4usize, 5] {
                    let (a, b, d) = (DIRS[sx], DIRS[sy], DIRS[sz]);
                    let normal = (a + b + d).normalize();
                    let shade = 0.7 + 0.3 * normal.y.max(0.0) - 0.15 * (-normal.y).max(0.0);
                    let color = [rgba[0] * shade, rgba[1] * shade, rgba[2] * shade, rgba[3]];
                    for p in [a, b, d] {
                        out.push(OverlayVertex {
                            position: (c + r * p).to_array(),
                            side: 0.0,
                            other: [0.0; 3],
                            _pad: 0.0,
                            color,
                        });
                    }
                }
            }
        }
    }
    for &(a, b, color) in &overlays.lines {
        if !a.is_finite() || !b.is_finite() {
            continue;
        }
        let v = |p: Vec3, o: Vec3, side: f32| OverlayVertex {
            position: p.to_array(),
            side,
            other: o.to_array(),
            _pad: 0.0,
            color,
        };
        // At `b` the screen direction b→a is reversed, so the side sign is
        // flipped to stay on the same geometric side as at `a`.
        let (ap, am, bp, bm) = (v(a, b, 1.0), v(a, b, -1.0), v(b, a, -1.0), v(b, a, 1.0));
        out.extend([ap, am, bp, bp, am, bm]);
    }
}

/// Builds the translucent surfaces of `overlays` into `out` (cleared
/// first): three vertices per kept triangle (`side = 0`), flat-shaded by
/// `0.7 + 0.3 · |n · l|` with `l` the default light direction, so curved
/// surfaces read as such. Triangles with a non-finite corner are skipped;
/// degenerate ones keep their colour unshaded (×0.7).
pub fn build_surface_vertices(overlays: &Overlays, out: &mut Vec<OverlayVertex>) {
    out.clear();
    let light = Vec3::new(0.4, 1.0, 0.6).normalize();
    for &([a, b, c], rgba) in &overlays.surfaces {
        if !(a.is_finite() && b.is_finite() && c.is_finite()) {
            continue;
        }
        let n = (b - a).cross(c - a).normalize_or_zero();
        let shade = 0.7 + 0.3 * n.dot(light).abs();
        let color = [rgba[0] * shade, rgba[1] * shade, rgba[2] * shade, rgba[3]];
        for p in [a, b, c] {
            out.push(OverlayVertex {
                position: p.to_array(),
                side: 0.0,
                other: [0.0; 3],
                _pad: 0.0,
                color,
            });
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn vertex_layout_offsets() {
        // The pipeline's attribute offsets (pipelines.rs) read these.
        use std::mem::{offset_of, size_of};
        assert_eq!(offset_of!(OverlayVertex, side), 12);
        assert_eq!(offset_of!(OverlayVertex, other), 16);
        assert_eq!(offset_of!(OverlayVertex, color), 32);
        assert_eq!(size_of::<OverlayVertex>(), 48);
    }

    #[test]
    fn contact_colours_by_distance() {
        // Inside: red; touching (0 and exactly 1 cm): lit; 10 cm and beyond: far.
        assert_eq!(contact_color(-0.001), PENETRATION_RGBA);
        assert_eq!(contact_color(0.0), CONTACT_RGBA);
        assert_eq!(contact_color(CONTACT_LIT_M), CONTACT_RGBA);
        assert_ne!(contact_color(0.0101), CONTACT_RGBA);
        assert_eq!(contact_color(CONTACT_FAR_M), FAR_RGBA);
        assert_eq!(contact_color(3.0), FAR_RGBA);
        assert_eq!(contact_color(f32::NAN), FAR_RGBA);
        // Halfway between 1 and 10 cm: halfway between amber and far.
        let mid = contact_color(0.055);
        assert!((mid[1] - 0.5 * (0.7 + FAR_RGBA[1])).abs() < 1e-5, "{mid:?}");
    }

    #[test]
    fn capsule_and_sphere_surfaces_lie_on_the_shape() {
        let (a, b, r) = (Vec3::new(0.1, 0.2, 0.3), Vec3::new(0.4, 0.9, 0.1), 0.05);
        let mut o = Overlays::default();
        o.add_capsule_surface(a, b, r, [1.0; 4], 16);
        // 16 around, 4 rings per cap: 2·4 + 2 rings → 9 bands of 16 quads,
        // minus the 16 zero-area triangles at each pole.
        assert_eq!(o.surfaces.len(), 9 * 16 * 2 - 2 * 16);
        for (tri, _) in &o.surfaces {
            for &x in tri {
                let t = ((x - a).dot(b - a) / (b - a).length_squared()).clamp(0.0, 1.0);
                assert!(((x - (a + t * (b - a))).length() - r).abs() < 1e-5);
            }
            // No degenerate triangle.
            assert!((tri[1] - tri[0]).cross(tri[2] - tri[0]).length() > 1e-9);
        }
        o.clear();
        let c = Vec3::new(-1.0, 1.5, 0.0);
        o.add_sphere_surface(c, 0.1, [1.0; 4], 8);
        // 8 around, 2 rings per cap, shared equator: 4 bands, 2 pole fans.
        assert_eq!(o.surfaces.len(), 4 * 8 * 2 - 2 * 8);
        for (tri, _) in &o.surfaces {
            for &x in tri {
                assert!(((x - c).length() - 0.1).abs() < 1e-5);
            }
        }
        let mut v = Vec::new();
        build_surface_vertices(&o, &mut v);
        assert_eq!(v.len(), 3 * o.surfaces.len());
    }

    #[test]
    fn surface_shading_and_skipping() {
        let mut o = Overlays::default();
        // Facing the light's y component only: n = +y, shade 0.7 + 0.3 · l.y.
        o.add_triangle_surface(Vec3::ZERO, Vec3::Z, Vec3::X, [1.0, 1.0, 1.0, 0.4]);
        o.add_triangle_surface(Vec3::ZERO, Vec3::NAN, Vec3::X, [1.0; 4]);
        let mut v = Vec::new();
        build_surface_vertices(&o, &mut v);
        assert_eq!(v.len(), 3);
        let ly = Vec3::new(0.4, 1.0, 0.6).normalize().y;
        assert!((v[0].color[0] - (0.7 + 0.3 * ly)).abs() < 1e-6);
        assert_eq!(v[0].color[3], 0.4);
    }

    #[test]
    fn arrow_head_strokes_point_back() {
        let mut o = Overlays::default();
        o.add_arrow(Vec3::ZERO, Vec3::new(0.0, 0.0, 1.0), [1.0; 4], 0.1);
        assert_eq!(o.lines.len(), 5);
        for &(p, q, _) in &o.lines[1..] {
            // Each stroke starts at the tip, has length 0.1 and leans back at 30°.
            assert_eq!(p, Vec3::Z);
            assert!(((q - p).length() - 0.1).abs() < 1e-6);
            assert!(((p - q).normalize().z - 0.75f32.sqrt()).abs() < 1e-6);
        }
        o.clear();
        o.add_arrow(Vec3::ONE, Vec3::ONE, [1.0; 4], 0.1);
        assert!(o.lines.is_empty());
        o.add_sphere_wireframe(Vec3::ZERO, 2.0, [1.0; 4], 12);
        assert_eq!(o.lines.len(), 36);
        assert!(o
            .lines
            .iter()
            .all(|(p, _, _)| (p.length() - 2.0).abs() < 1e-5));
    }

    #[test]
    fn octahedron_vertices_lie_at_radius() {
        let o = Overlays {
            points: vec![(Vec3::new(1.0, 2.0, 3.0), 0.02, [1.0, 0.0, 0.0, 1.0])],
            ..Overlays::default()
        };
        let mut v = Vec::new();
        build_overlay_vertices(&o, &mut v);
        assert_eq!(v.len(), VERTICES_PER_POINT);
        for x in &v {
            // Every octahedron vertex is a centre ± radius along one axis.
            let d = Vec3::from(x.position) - Vec3::new(1.0, 2.0, 3.0);
            assert!((d.length() - 0.02).abs() < 1e-6);
            assert_eq!(x.side, 0.0);
        }
        // 8 faces, each with a consistent outward normal (the face centroid
        // direction) of unit length after normalisation: faces are distinct.
        let mut centroids: Vec<Vec3> = v
            .chunks(3)
            .map(|t| {
                t.iter().map(|x| Vec3::from(x.position)).sum::<Vec3>() / 3.0
                    - Vec3::new(1.0, 2.0, 3.0)
            })
            .collect();
        centroids.dedup_by(|a, b| (*a - *b).length() < 1e-6);
        assert_eq!(centroids.len(), 8);
    }

    #[test]
    fn line_quad_has_both_sides_at_both_ends() {
        let (a, b) = (Vec3::ZERO, Vec3::X);
        let o = Overlays {
            lines: vec![(a, b, [0.0, 1.0, 0.0, 1.0])],
            ..Overlays::default()
        };
        let mut v = Vec::new();
        build_overlay_vertices(&o, &mut v);
        assert_eq!(v.len(), VERTICES_PER_LINE);
        // Geometric side = side · (sign of the direction to `other`): at `a`
        // the direction is +x, at `b` it is −x. Each triangle must span both
        // geometric sides (no zero-area strip) and both ends.
        let geo =
            |x: &OverlayVertex| x.side * (Vec3::from(x.other) - Vec3::from(x.position)).x.signum();
        for t in v.chunks(3) {
            assert!(t.iter().any(|x| geo(x) > 0.0) && t.iter().any(|x| geo(x) < 0.0));
            assert!(
                t.iter().any(|x| x.position == [0.0; 3])
                    && t.iter().any(|x| x.position == [1.0, 0.0, 0.0])
            );
        }
        // Across the quad, each (end, geometric side) corner appears.
        for end in [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]] {
            for s in [1.0, -1.0] {
                assert!(v.iter().any(|x| x.position == end && geo(x) == s));
            }
        }
    }

    #[test]
    fn bad_items_are_skipped() {
        let o = Overlays {
            points: vec![
                (Vec3::ZERO, 0.0, [1.0; 4]),
                (Vec3::NAN, 0.1, [1.0; 4]),
                (Vec3::ONE, 0.1, [1.0; 4]),
            ],
            lines: vec![(Vec3::ZERO, Vec3::splat(f32::INFINITY), [1.0; 4])],
            ..Overlays::default()
        };
        let mut v = Vec::new();
        build_overlay_vertices(&o, &mut v);
        assert_eq!(v.len(), VERTICES_PER_POINT);
    }

    #[test]
    fn wireframes_count_edges_and_radius() {
        let mut o = Overlays::default();
        o.add_triangle_wireframe(Vec3::ZERO, Vec3::X, Vec3::Y, [1.0; 4]);
        assert_eq!(o.lines.len(), 3);
        o.clear();
        let (a, b, r) = (Vec3::ZERO, Vec3::new(0.0, 0.3, 0.0), 0.05);
        o.add_capsule_wireframe(a, b, r, [1.0; 4], 16);
        // 2 rings × 16 + 4 sides + 2 caps × 2 arcs × 8 edges.
        assert_eq!(o.lines.len(), 2 * 16 + 4 + 2 * 2 * 8);
        // Every vertex lies on the capsule surface: distance r from the axis segment.
        for &(p, q, _) in &o.lines {
            for x in [p, q] {
                let t = ((x - a).dot(b - a) / (b - a).length_squared()).clamp(0.0, 1.0);
                assert!(((x - (a + t * (b - a))).length() - r).abs() < 1e-5);
            }
        }
    }
}
