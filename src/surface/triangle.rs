//! [`Triangle`]: closest-point projection with its Voronoi-region location,
//! barycentric normalised coordinates, normals and signed distance.
//!
//! Winding convention: the outward normal is `normalize((b − a) × (c − a))`,
//! so the vertices run counter-clockwise seen from outside the body (the
//! glTF front-face convention). Edge `i` runs from vertex `i` to vertex
//! `(i + 1) % 3`: edge 0 is `ab`, edge 1 is `bc`, edge 2 is `ca`.

use glam::{Affine3A, Vec3};
use serde::{Deserialize, Serialize};

use super::{Projection, SurfacePrimitive, TINY_LENGTH_SQUARED};

/// A triangle of the coarse body surface (trunk, face, palm, sole).
///
/// The vertices are in some frame: a surface element is stored in its bone's
/// local frame and posed with [`Triangle::transformed`] by the bone's world
/// transform. Vertices are counter-clockwise seen from the outside (see the
/// module docs).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Triangle {
    /// First vertex, metres.
    pub a: Vec3,
    /// Second vertex, metres.
    pub b: Vec3,
    /// Third vertex, metres.
    pub c: Vec3,
}

/// Barycentric coordinates `(u, v, w)`: the weights of `a`, `b`, `c`.
///
/// For a point of the triangle `u + v + w = 1` and all three are in `[0, 1]`.
/// They do not depend on the triangle's size or shape, so the same
/// coordinates on another triangle name the corresponding place.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct TriangleCoords {
    /// Weight of vertex `a`.
    pub u: f32,
    /// Weight of vertex `b`.
    pub v: f32,
    /// Weight of vertex `c`.
    pub w: f32,
}

impl TriangleCoords {
    /// Coordinates from `[u, v, w]`.
    #[inline]
    pub fn from_array(uvw: [f32; 3]) -> Self {
        Self {
            u: uvw[0],
            v: uvw[1],
            w: uvw[2],
        }
    }

    /// `[u, v, w]`.
    #[inline]
    pub fn to_array(self) -> [f32; 3] {
        [self.u, self.v, self.w]
    }
}

/// Which feature of the triangle a projection lies on (as in parry's
/// `TrianglePointLocation`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum TrianglePointLocation {
    /// On vertex `i` (0 = `a`, 1 = `b`, 2 = `c`).
    OnVertex(u32),
    /// Inside edge `i` (from vertex `i` to vertex `(i + 1) % 3`), with the
    /// weights `[s, e]` of its start and end vertices (`s + e = 1`).
    OnEdge(u32, [f32; 2]),
    /// Inside the face, with barycentrics `[u, v, w]`.
    OnFace([f32; 3]),
}

impl TrianglePointLocation {
    /// The barycentric coordinates of the located point.
    #[inline]
    pub fn barycentrics(&self) -> TriangleCoords {
        let mut uvw = [0.0; 3];
        match *self {
            TrianglePointLocation::OnVertex(i) => uvw[i as usize % 3] = 1.0,
            TrianglePointLocation::OnEdge(i, [s, e]) => {
                let i = i as usize % 3;
                uvw[i] = s;
                uvw[(i + 1) % 3] = e;
            }
            TrianglePointLocation::OnFace(f) => uvw = f,
        }
        TriangleCoords::from_array(uvw)
    }
}

impl Triangle {
    /// A triangle with vertices `a`, `b`, `c` (counter-clockwise seen from outside).
    #[inline]
    pub const fn new(a: Vec3, b: Vec3, c: Vec3) -> Self {
        Self { a, b, c }
    }

    /// The vertices as an array `[a, b, c]`.
    #[inline]
    pub fn vertices(&self) -> [Vec3; 3] {
        [self.a, self.b, self.c]
    }

    /// `(b − a) × (c − a)`: twice the area times the outward normal.
    #[inline]
    pub fn scaled_normal(&self) -> Vec3 {
        (self.b - self.a).cross(self.c - self.a)
    }

    /// Whether the triangle has (almost) no area: `|(b−a)×(c−a)|²` below
    /// 10⁻¹⁰ times the fourth power of its longest edge (interior angles
    /// under about 10⁻⁵ rad), or all vertices within about 10⁻⁸ m.
    #[inline]
    pub fn is_degenerate(&self) -> bool {
        let e2 = self.longest_edge().1;
        let n2 = self.scaled_normal().length_squared();
        !(e2 > TINY_LENGTH_SQUARED && n2 > 1e-10 * e2 * e2)
    }

    /// Index of the longest edge and its squared length.
    #[inline]
    fn longest_edge(&self) -> (usize, f32) {
        let l = [
            (self.b - self.a).length_squared(),
            (self.c - self.b).length_squared(),
            (self.a - self.c).length_squared(),
        ];
        let mut i = 0;
        if l[1] > l[i] {
            i = 1;
        }
        if l[2] > l[i] {
            i = 2;
        }
        (i, l[i])
    }

    /// Unit outward face normal `normalize((b − a) × (c − a))`.
    ///
    /// For a degenerate triangle (see [`Triangle::is_degenerate`]) the face
    /// normal is undefined and a fixed unit vector perpendicular to the
    /// longest edge is returned (`+Y` if all vertices coincide); it is finite
    /// but has no anatomical meaning.
    #[inline]
    pub fn face_normal(&self) -> Vec3 {
        if !self.is_degenerate() {
            return self.scaled_normal().normalize();
        }
        let (i, e2) = self.longest_edge();
        if e2 <= TINY_LENGTH_SQUARED {
            return Vec3::Y;
        }
        let v = self.vertices();
        (v[(i + 1) % 3] - v[i]).normalize().any_orthonormal_vector()
    }

    /// The closest point of the triangle to `p` and the feature it lies on.
    ///
    /// Voronoi-region classification (Ericson, *Real-Time Collision
    /// Detection*, §5.1.5). A degenerate triangle is treated as its longest
    /// edge (a segment, or a point if all vertices coincide), so the result
    /// is always finite and still the closest point.
    #[inline]
    pub fn locate(&self, p: Vec3) -> (Vec3, TrianglePointLocation) {
        if self.is_degenerate() {
            return self.locate_degenerate(p);
        }
        self.locate_regular(p)
    }

    /// [`Triangle::locate`] without the degeneracy test, for callers that
    /// checked [`Triangle::is_degenerate`] once for many queries.
    /// Precondition: the triangle is not degenerate (else the result may
    /// not be finite).
    #[inline]
    pub(crate) fn locate_regular(&self, p: Vec3) -> (Vec3, TrianglePointLocation) {
        use TrianglePointLocation::*;
        debug_assert!(!self.is_degenerate());
        let (a, b, c) = (self.a, self.b, self.c);
        let ab = b - a;
        let ac = c - a;
        let ap = p - a;
        let d1 = ab.dot(ap);
        let d2 = ac.dot(ap);
        if d1 <= 0.0 && d2 <= 0.0 {
            return (a, OnVertex(0));
        }
        let bp = p - b;
        let d3 = ab.dot(bp);
        let d4 = ac.dot(bp);
        if d3 >= 0.0 && d4 <= d3 {
            return (b, OnVertex(1));
        }
        let vc = d1 * d4 - d3 * d2;
        if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
            let t = d1 / (d1 - d3);
            return (a + ab * t, OnEdge(0, [1.0 - t, t]));
        }
        let cp = p - c;
        let d5 = ab.dot(cp);
        let d6 = ac.dot(cp);
        if d6 >= 0.0 && d5 <= d6 {
            return (c, OnVertex(2));
        }
        let vb = d5 * d2 - d1 * d6;
        if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
            // On edge ca; `t` is the weight of c.
            let t = d2 / (d2 - d6);
            return (a + ac * t, OnEdge(2, [t, 1.0 - t]));
        }
        let va = d3 * d6 - d5 * d4;
        if va <= 0.0 && d4 - d3 >= 0.0 && d5 - d6 >= 0.0 {
            let t = (d4 - d3) / ((d4 - d3) + (d5 - d6));
            return (b + (c - b) * t, OnEdge(1, [1.0 - t, t]));
        }
        // Inside the face: va + vb + vc = |ab × ac|² > 0 (not degenerate).
        let denom = 1.0 / (va + vb + vc);
        let v = vb * denom;
        let w = vc * denom;
        (a + ab * v + ac * w, OnFace([1.0 - v - w, v, w]))
    }

    /// [`Triangle::locate`] for a zero-area triangle: closest point on the
    /// longest edge, which covers the third vertex when all are collinear.
    #[cold]
    fn locate_degenerate(&self, p: Vec3) -> (Vec3, TrianglePointLocation) {
        use TrianglePointLocation::*;
        let (i, e2) = self.longest_edge();
        if e2 <= TINY_LENGTH_SQUARED {
            return (self.a, OnVertex(0));
        }
        let v = self.vertices();
        let (s, e) = (v[i], v[(i + 1) % 3]);
        let t = ((p - s).dot(e - s) / e2).clamp(0.0, 1.0);
        let j = (i as u32 + 1) % 3;
        match t {
            t if t <= 0.0 => (s, OnVertex(i as u32)),
            t if t >= 1.0 => (e, OnVertex(j)),
            t => (s + (e - s) * t, OnEdge(i as u32, [1.0 - t, t])),
        }
    }

    /// Projection of `p` together with the feature it lies on.
    #[inline]
    pub fn project_with_location(
        &self,
        p: Vec3,
    ) -> (Projection<TriangleCoords>, TrianglePointLocation) {
        let (point, loc) = self.locate(p);
        let normal = self.face_normal();
        let d = p - point;
        let dist = d.length();
        let signed_distance = if d.dot(normal) < 0.0 { -dist } else { dist };
        (
            Projection {
                point,
                coords: loc.barycentrics(),
                normal,
                signed_distance,
            },
            loc,
        )
    }

    /// The triangle posed by `world_from_bone`: each vertex is transformed.
    ///
    /// Exact for any affine map (barycentrics are affine-invariant). A map
    /// with a reflection (negative determinant) reverses the winding, so the
    /// [`Triangle::face_normal`] of the result points inward.
    #[inline]
    pub fn transformed(&self, world_from_bone: &Affine3A) -> Self {
        Self {
            a: world_from_bone.transform_point3(self.a),
            b: world_from_bone.transform_point3(self.b),
            c: world_from_bone.transform_point3(self.c),
        }
    }
}

impl SurfacePrimitive for Triangle {
    type Coords = TriangleCoords;

    /// Closest point of the triangle to `p` ([`Triangle::locate`]), its
    /// barycentrics, the face normal, and `±|p − point|` with the sign of
    /// `(p − point) · normal` (points in the triangle's plane count as
    /// positive). Behind the triangle and outside its prism the sign still
    /// follows the plane: a triangle is an open surface.
    #[inline]
    fn project(&self, p: Vec3) -> Projection<TriangleCoords> {
        self.project_with_location(p).0
    }

    /// `u a + v b + w c`. Precondition for a point of the triangle:
    /// `u + v + w = 1`, all ≥ 0 (otherwise the affine combination is returned
    /// as is).
    #[inline]
    fn point_at(&self, c: &TriangleCoords) -> Vec3 {
        self.a * c.u + self.b * c.v + self.c * c.w
    }

    /// The face normal (constant over the triangle); see
    /// [`super::Projection::direction_to`] for the direction that varies
    /// continuously near edges and vertices.
    #[inline]
    fn normal_at(&self, _c: &TriangleCoords) -> Vec3 {
        self.face_normal()
    }

    #[inline]
    fn signed_distance(&self, p: Vec3) -> f32 {
        self.project(p).signed_distance
    }
}

#[cfg(test)]
mod tests {
    use super::super::testutil::*;
    use super::*;
    use TrianglePointLocation::*;

    /// Right triangle in the z = 0 plane, CCW seen from +Z, so its normal is +Z.
    fn unit_tri() -> Triangle {
        Triangle::new(Vec3::ZERO, Vec3::X, Vec3::Y)
    }

    fn random_tri(rng: &mut Rng) -> Triangle {
        Triangle::new(
            rng.vec3(-1.0, 1.0),
            rng.vec3(-1.0, 1.0),
            rng.vec3(-1.0, 1.0),
        )
    }

    fn random_coords(rng: &mut Rng) -> TriangleCoords {
        // A third of the samples on the face, a third on an edge, a third on a vertex.
        let mut uvw = match rng.next_u64() % 3 {
            0 => {
                let (mut s, mut t) = (rng.f32(), rng.f32());
                if s + t > 1.0 {
                    (s, t) = (1.0 - s, 1.0 - t);
                }
                [1.0 - s - t, s, t]
            }
            1 => {
                let s = rng.f32();
                [1.0 - s, s, 0.0]
            }
            _ => [1.0, 0.0, 0.0],
        };
        uvw.rotate_right((rng.next_u64() % 3) as usize);
        TriangleCoords::from_array(uvw)
    }

    fn coords_close(a: TriangleCoords, b: TriangleCoords, tol: f32) -> bool {
        a.to_array()
            .iter()
            .zip(b.to_array())
            .all(|(x, y)| (x - y).abs() <= tol)
    }

    /// Each Voronoi region of the unit right triangle, with expected answers
    /// worked by hand: the projection is the foot of the perpendicular onto
    /// the plane, edge line or vertex of that region.
    #[test]
    fn closed_form_regions() {
        let t = unit_tri();
        assert_close(t.face_normal(), Vec3::Z, 1e-7);
        let cases: [(Vec3, Vec3, TrianglePointLocation, f32); 7] = [
            // Above the face: straight down, barycentrics (1 − x − y, x, y).
            (
                Vec3::new(0.25, 0.25, 2.0),
                Vec3::new(0.25, 0.25, 0.0),
                OnFace([0.5, 0.25, 0.25]),
                2.0,
            ),
            // Below and outside at vertex a: the distance is |p| = √11, behind → negative.
            (
                Vec3::new(-1.0, -1.0, -3.0),
                Vec3::ZERO,
                OnVertex(0),
                -(11f32).sqrt(),
            ),
            // In-plane below edge ab: foot at its midpoint, distance 1, in-plane counts as positive.
            (
                Vec3::new(0.5, -1.0, 0.0),
                Vec3::new(0.5, 0.0, 0.0),
                OnEdge(0, [0.5, 0.5]),
                1.0,
            ),
            // Beyond the hypotenuse bc: foot at its midpoint, distance |(0.5, 0.5)| = √0.5.
            (
                Vec3::new(1.0, 1.0, 0.0),
                Vec3::new(0.5, 0.5, 0.0),
                OnEdge(1, [0.5, 0.5]),
                0.5f32.sqrt(),
            ),
            // Left of edge ca, above: foot (0, 0.5, 0), distance √2.
            (
                Vec3::new(-1.0, 0.5, 1.0),
                Vec3::new(0.0, 0.5, 0.0),
                OnEdge(2, [0.5, 0.5]),
                2f32.sqrt(),
            ),
            // Past vertex b: the edge-ab and edge-bc feet fall beyond b.
            (Vec3::new(2.0, -1.0, 0.0), Vec3::X, OnVertex(1), 2f32.sqrt()),
            // Past vertex c.
            (Vec3::new(-1.0, 3.0, 0.0), Vec3::Y, OnVertex(2), 5f32.sqrt()),
        ];
        for (p, x, loc, sd) in cases {
            let (q, l) = t.project_with_location(p);
            assert_close(q.point, x, 1e-6);
            assert_eq!(
                std::mem::discriminant(&l),
                std::mem::discriminant(&loc),
                "{p}"
            );
            assert!(
                coords_close(l.barycentrics(), loc.barycentrics(), 1e-6),
                "{p}: {l:?} vs {loc:?}"
            );
            assert_near(q.signed_distance, sd, 1e-5);
            assert_close(t.point_at(&q.coords), x, 1e-6);
        }
    }

    /// The projection is no farther than any of ~20k surface samples (it is
    /// the exact minimum, so only rounding slack is allowed), lies on the
    /// triangle, and is within one sample spacing of the best sample.
    #[test]
    fn projection_beats_brute_force_sampling() {
        let mut rng = Rng::new(11);
        const N: usize = 200;
        for _ in 0..6 {
            let t = random_tri(&mut rng);
            let mut samples = Vec::with_capacity(N * N / 2);
            for i in 0..=N {
                for j in 0..=(N - i) {
                    let (v, w) = (i as f32 / N as f32, j as f32 / N as f32);
                    samples.push(t.point_at(&TriangleCoords {
                        u: 1.0 - v - w,
                        v,
                        w,
                    }));
                }
            }
            let spacing = [t.b - t.a, t.c - t.a]
                .iter()
                .map(|e| e.length())
                .sum::<f32>()
                / N as f32;
            for _ in 0..40 {
                let p = rng.vec3(-2.0, 2.0);
                let q = t.project(p);
                let d = (p - q.point).length();
                let best = samples
                    .iter()
                    .map(|s| (p - *s).length())
                    .fold(f32::INFINITY, f32::min);
                assert!(d <= best + 1e-5, "projection {d} worse than sample {best}");
                assert!(
                    best - d <= spacing,
                    "projection {d} suspiciously better than {best}"
                );
                let c = q.coords.to_array();
                assert!(
                    c.iter().all(|&x| x >= -1e-6) && (c.iter().sum::<f32>() - 1.0).abs() < 1e-5
                );
                assert_near((q.point - t.a).dot(t.face_normal()), 0.0, 1e-5);
            }
        }
    }

    /// Barycentrics → point → barycentrics over face, edges and vertices.
    /// Random triangles are well-shaped enough (checked) for 10⁻⁴ recovery.
    #[test]
    fn coords_round_trip() {
        let mut rng = Rng::new(12);
        let mut n = 0;
        while n < 2000 {
            let t = random_tri(&mut rng);
            // Skip slivers: barycentric recovery is ill-conditioned on them.
            let e_max = [t.b - t.a, t.c - t.b, t.a - t.c]
                .iter()
                .map(|e| e.length_squared())
                .fold(0.0, f32::max);
            if t.scaled_normal().length_squared() < 0.05 * e_max * e_max {
                continue;
            }
            let c = random_coords(&mut rng);
            let q = t.project(t.point_at(&c));
            assert!(coords_close(q.coords, c, 1e-4), "{c:?} -> {:?}", q.coords);
            assert!(q.signed_distance.abs() < 1e-5);
            n += 1;
        }
    }

    /// Point → barycentrics → point reproduces the projection (affine
    /// reconstruction of the located point).
    #[test]
    fn point_round_trip() {
        let mut rng = Rng::new(13);
        for _ in 0..2000 {
            let t = random_tri(&mut rng);
            let p = rng.vec3(-2.0, 2.0);
            let q = t.project(p);
            assert_close(t.point_at(&q.coords), q.point, 2e-6);
        }
    }

    /// Transposition: barycentrics found on one triangle, applied to another,
    /// give the same weighted combination of its vertices, and that point
    /// projects back to the same barycentrics there.
    #[test]
    fn transposition_reproduces_weighted_vertices() {
        let src = unit_tri();
        let dst = Triangle::new(
            Vec3::new(1.0, 2.0, 3.0),
            Vec3::new(4.0, 2.0, 3.0),
            Vec3::new(1.0, 2.5, 5.0),
        );
        let q = src.project(Vec3::new(0.2, 0.3, 0.7));
        // (0.2, 0.3) in the unit right triangle has barycentrics (0.5, 0.2, 0.3).
        assert!(coords_close(
            q.coords,
            TriangleCoords {
                u: 0.5,
                v: 0.2,
                w: 0.3
            },
            1e-6
        ));
        let x = dst.point_at(&q.coords);
        assert_close(x, dst.a * 0.5 + dst.b * 0.2 + dst.c * 0.3, 1e-6);
        assert!(coords_close(dst.project(x).coords, q.coords, 1e-5));
    }

    /// Points displaced along the face normal have positive signed distance,
    /// against it negative; the normal is unit and has the sign of
    /// `p − projection` on the positive side.
    #[test]
    fn signed_distance_and_normals() {
        let mut rng = Rng::new(14);
        for _ in 0..500 {
            let t = random_tri(&mut rng);
            if t.is_degenerate() {
                continue;
            }
            let n = t.face_normal();
            assert_near(n.length(), 1.0, 1e-6);
            let x = t.point_at(&random_coords(&mut rng));
            let h = rng.range(0.01, 1.0);
            assert!(t.signed_distance(x + n * h) > 0.0);
            assert!(t.signed_distance(x - n * h) < 0.0);
            let p = rng.vec3(-2.0, 2.0);
            let q = t.project(p);
            if q.signed_distance > 0.0 {
                assert!(q.normal.dot(p - q.point) >= -1e-6);
                assert!(q.direction_to(p).dot(q.normal) >= -1e-6);
            }
        }
    }

    /// Sweeping across the vertex, edge and face regions: projection onto a
    /// convex set is 1-Lipschitz, so a step of δ moves the projection by at
    /// most δ (plus rounding); the sweeps pass through all seven regions.
    #[test]
    fn continuity_across_regions() {
        let t = unit_tri();
        let lines = [
            (Vec3::new(-1.0, -0.5, 0.3), Vec3::new(2.0, 1.0, -0.2)),
            (Vec3::new(-0.5, 2.0, 0.0), Vec3::new(1.5, -1.0, 0.0)),
            (Vec3::new(-1.0, 0.3, 0.01), Vec3::new(1.0, 0.3, 0.01)),
        ];
        let steps = 20_000;
        for (from, to) in lines {
            let delta = (to - from).length() / steps as f32;
            let mut prev = t.project(from).point;
            for k in 1..=steps {
                let p = from.lerp(to, k as f32 / steps as f32);
                let x = t.project(p).point;
                assert!((x - prev).length() <= delta + 1e-6, "jump at {p}");
                prev = x;
            }
        }
    }

    /// Projection commutes with rigid motions: posing the triangle and the
    /// point together poses the projection and keeps the barycentrics.
    #[test]
    fn invariant_under_rigid_transforms() {
        let mut rng = Rng::new(15);
        for _ in 0..500 {
            let t = random_tri(&mut rng);
            let m = rng.rigid();
            let p = rng.vec3(-2.0, 2.0);
            let q = t.project(p);
            let qw = t.transformed(&m).project(m.transform_point3(p));
            assert_close(qw.point, m.transform_point3(q.point), 1e-5);
            assert_near(qw.signed_distance, q.signed_distance, 1e-5);
            if !t.is_degenerate() {
                assert_close(qw.normal, m.transform_vector3(q.normal), 1e-4);
                assert!(coords_close(qw.coords, q.coords, 1e-3));
            }
        }
    }

    /// Zero-area triangles: collinear vertices project onto the segment they
    /// span (closed form: the foot on the x axis), coincident vertices onto
    /// the point; everything finite.
    #[test]
    fn degenerate_triangles_are_finite() {
        let line = Triangle::new(
            Vec3::ZERO,
            Vec3::new(2.0, 0.0, 0.0),
            Vec3::new(1.0, 0.0, 0.0),
        );
        assert!(line.is_degenerate());
        let q = line.project(Vec3::new(1.5, 1.0, 0.0));
        assert_close(q.point, Vec3::new(1.5, 0.0, 0.0), 1e-6);
        assert_close(line.point_at(&q.coords), q.point, 1e-6);
        assert_near(q.signed_distance.abs(), 1.0, 1e-6);
        assert_near(q.normal.length(), 1.0, 1e-6);
        assert_near(q.normal.dot(Vec3::X), 0.0, 1e-6);
        // Beyond the end: vertex b.
        assert_close(
            line.project(Vec3::new(3.0, 0.0, 1.0)).point,
            Vec3::new(2.0, 0.0, 0.0),
            1e-6,
        );

        let dot = Triangle::new(Vec3::ONE, Vec3::ONE, Vec3::ONE);
        let q = dot.project(Vec3::new(1.0, 4.0, 5.0));
        assert_close(q.point, Vec3::ONE, 0.0);
        assert_near(q.signed_distance.abs(), 5.0, 1e-6);
        assert!(q.normal.is_finite() && q.coords.to_array().iter().all(|x| x.is_finite()));
        // Query exactly on a vertex of a good triangle.
        let q = unit_tri().project(Vec3::X);
        assert_eq!(q.signed_distance, 0.0);
        assert_close(q.direction_to(Vec3::X), Vec3::Z, 0.0);
    }
}
