//! [`Overlays`]: points and lines drawn on top of the scene (coarse surface
//! elements, targets, retro-projection vectors, contacts…; the callers choose
//! colours and meaning), and the pure geometry building behind them.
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
}

impl Overlays {
    /// Removes every point and line (keeps the allocations).
    pub fn clear(&mut self) {
        self.points.clear();
        self.lines.clear();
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
        if !c.is_finite() || !(r > 0.0 && r.is_finite()) {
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn octahedron_vertices_lie_at_radius() {
        let o = Overlays {
            points: vec![(Vec3::new(1.0, 2.0, 3.0), 0.02, [1.0, 0.0, 0.0, 1.0])],
            lines: vec![],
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
            points: vec![],
            lines: vec![(a, b, [0.0, 1.0, 0.0, 1.0])],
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
