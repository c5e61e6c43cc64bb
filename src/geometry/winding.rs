//! Generalised winding number (Jacobson, Kavan & Sorkine-Hornung, "Robust
//! Inside-Outside Segmentation using Generalized Winding Numbers", SIGGRAPH
//! 2013): `w(p) = Σ_t Ω_t(p) / 4π`, the signed solid angles of the
//! triangles seen from `p`.
//!
//! For a closed, consistently oriented mesh with outward (counter-clockwise
//! seen from outside) faces, `w = 1` inside and `0` outside; for open or
//! broken meshes it degrades smoothly (e.g. ½ across the opening of a
//! hemisphere), which is what makes it robust for inside/outside tests on
//! real avatar meshes with holes (eyes, mouth, neck seams).
//!
//! Cost: [`winding_number`] is exact and brute force, O(T) per query (one
//! `atan2` per triangle, in `f64`). [`TriangleBvh::winding_number_fast`]
//! is the hierarchical approximation of Barill, Dickson, Schmidt, Levin &
//! Jacobson, "Fast Winding Numbers for Soups and Clouds" (SIGGRAPH 2018),
//! to first order: a BVH node far enough from the query (distance to its
//! centre > β × its radius) contributes the solid angle of its summed area
//! vector seen as a dipole, `A·(c − p) / |c − p|³`; nearer nodes are opened
//! and leaves are evaluated exactly. Roughly O(log T) per query far from
//! the surface; accuracy is controlled by β (see its docs).

use glam::{DVec3, Vec3};

use super::point_mesh::{MeshHit, TriangleBvh};

/// Signed solid angle (steradians, in (−2π, 2π)) of triangle `(a, b, c)`
/// seen from `p`, by van Oosterom & Strackee (1983):
/// `tan(Ω/2) = A·(B×C) / (|A||B||C| + (A·B)|C| + (B·C)|A| + (C·A)|B|)`
/// with `A = a − p` etc. Positive when `p` is on the side opposite the
/// counter-clockwise normal `(b − a) × (c − a)`. Zero when `p` lies in the
/// triangle's plane outside it or on a vertex (finite in all cases).
pub fn triangle_solid_angle(p: Vec3, a: Vec3, b: Vec3, c: Vec3) -> f64 {
    let (p, a, b, c) = (p.as_dvec3(), a.as_dvec3(), b.as_dvec3(), c.as_dvec3());
    solid_angle_f64(a - p, b - p, c - p)
}

fn solid_angle_f64(a: DVec3, b: DVec3, c: DVec3) -> f64 {
    let (la, lb, lc) = (a.length(), b.length(), c.length());
    let num = a.dot(b.cross(c));
    let den = la * lb * lc + a.dot(b) * lc + b.dot(c) * la + c.dot(a) * lb;
    if num == 0.0 && den == 0.0 {
        return 0.0;
    }
    2.0 * num.atan2(den)
}

/// Generalised winding number of the mesh (`positions`, triangle list
/// `indices`) at `p`: ≈1 inside a closed outward-oriented mesh, ≈0 outside,
/// fractional near holes. O(T); allocation-free.
///
/// # Panics
/// If an index is out of range of `positions` (mesh invariant).
pub fn winding_number(positions: &[Vec3], indices: &[u32], p: Vec3) -> f32 {
    let pd = p.as_dvec3();
    let mut sum = 0.0f64;
    for t in indices.chunks_exact(3) {
        let v = |i: u32| positions[i as usize].as_dvec3() - pd;
        sum += solid_angle_f64(v(t[0]), v(t[1]), v(t[2]));
    }
    (sum / (4.0 * std::f64::consts::PI)) as f32
}

impl TriangleBvh {
    /// Approximate generalised winding number at `p` (see the module docs),
    /// with opening parameter `beta` (≥ 1; 3 is a good default). Nodes whose
    /// centre is farther than `beta · radius` use the dipole term (first
    /// order only: no quadrupole correction). Measured maximum |error| against
    /// [`winding_number`] on unit icospheres (1 280 and 5 120 triangles),
    /// queries at least 0.02 from the surface: β = 2 → 0.023 / 0.029,
    /// β = 3 → 0.010 / 0.012, β = 4 → 0.006 / 0.005. Thresholding at ½ thus
    /// classifies inside/outside reliably away from the surface; use the
    /// exact sum where |w − ½| is small. Allocation-free.
    pub fn winding_number_fast(&self, p: Vec3, beta: f32) -> f32 {
        if self.nodes.is_empty() {
            return 0.0;
        }
        let pd = p.as_dvec3();
        let beta = beta.max(1.0);
        let mut sum = 0.0f64;
        let mut stack = [0u32; 64];
        let mut top = 1usize;
        while top > 0 {
            top -= 1;
            let ni = stack[top] as usize;
            let (node, dip) = (&self.nodes[ni], &self.dipoles[ni]);
            let to_centre = dip.centre - p;
            let dist = to_centre.length();
            if dist > beta * dip.radius {
                let (d, a) = (to_centre.as_dvec3(), dip.area_vec.as_dvec3());
                sum += a.dot(d) / (dist as f64).powi(3);
            } else if node.count > 0 {
                for [a, b, c] in
                    &self.triangles[node.start as usize..(node.start + node.count) as usize]
                {
                    sum += solid_angle_f64(a.as_dvec3() - pd, b.as_dvec3() - pd, c.as_dvec3() - pd);
                }
            } else if top + 2 <= stack.len() {
                stack[top] = node.start;
                stack[top + 1] = node.start + 1;
                top += 2;
            } else {
                debug_assert!(false, "BVH deeper than the traversal stack");
            }
        }
        (sum / (4.0 * std::f64::consts::PI)) as f32
    }

    /// Exact generalised winding number over the BVH's triangles (as
    /// [`winding_number`] on the mesh it was built from). O(T).
    pub fn winding_number_exact(&self, p: Vec3) -> f32 {
        let pd = p.as_dvec3();
        let sum: f64 = self
            .triangles
            .iter()
            .map(|[a, b, c]| {
                solid_angle_f64(a.as_dvec3() - pd, b.as_dvec3() - pd, c.as_dvec3() - pd)
            })
            .sum();
        (sum / (4.0 * std::f64::consts::PI)) as f32
    }

    /// Signed distance from `p` to the mesh, metres: negative inside
    /// (winding number > ½), with the closest point. The winding number is
    /// the fast one (β = 3), recomputed exactly when it lies within 0.1 of ½,
    /// so the sign is that of the exact test wherever the fast error (< 0.02,
    /// see [`TriangleBvh::winding_number_fast`]) could matter. `None` for an
    /// empty mesh.
    pub fn signed_distance(&self, p: Vec3) -> Option<(f32, MeshHit)> {
        let hit = self.closest_point(p)?;
        let mut w = self.winding_number_fast(p, 3.0);
        if (w - 0.5).abs() < 0.1 {
            w = self.winding_number_exact(p);
        }
        let d = hit.distance();
        Some((if w > 0.5 { -d } else { d }, hit))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::point_mesh::tests::{cuboid, icosphere};
    use crate::geometry::test_rng::Rng;

    #[test]
    fn closed_meshes_inside_one_outside_zero() {
        // A closed outward-oriented surface encloses every inner point once:
        // the solid angles sum to 4π inside and cancel to 0 outside.
        let mut r = Rng(51);
        let (sv, si) = icosphere(2, 1.0);
        let h = Vec3::new(0.4, 0.7, 0.3);
        let (bv, bi) = cuboid(h);
        for _ in 0..300 {
            let p = r.unit() * r.range(0.0, 0.95);
            assert!((winding_number(&sv, &si, p) - 1.0).abs() < 1e-4, "{p}");
            let q = r.unit() * r.range(1.05, 5.0);
            assert!(winding_number(&sv, &si, q).abs() < 1e-4, "{q}");
            let inside =
                Vec3::new(r.range(-1.0, 1.0), r.range(-1.0, 1.0), r.range(-1.0, 1.0)) * h * 0.98;
            assert!(
                (winding_number(&bv, &bi, inside) - 1.0).abs() < 1e-4,
                "{inside}"
            );
            let outside = r.vec3(2.0);
            if (outside.abs() - h).max_element() > 0.01 {
                assert!(winding_number(&bv, &bi, outside).abs() < 1e-4, "{outside}");
            }
        }
        // Flipping every face negates the winding number (orientation matters).
        let flipped: Vec<u32> = si.chunks(3).flat_map(|t| [t[0], t[2], t[1]]).collect();
        assert!((winding_number(&sv, &flipped, Vec3::ZERO) + 1.0).abs() < 1e-4);
    }

    /// An open unit hemisphere (y ≥ 0) as a UV grid, outward faces; its
    /// open boundary is the 32-gon in the plane y = 0.
    fn hemisphere() -> (Vec<Vec3>, Vec<u32>) {
        let (rings, segs) = (12, 32);
        let mut v = Vec::new();
        for i in 0..=rings {
            let th = std::f32::consts::FRAC_PI_2 * i as f32 / rings as f32; // 0 at the equator
            for j in 0..segs {
                let ph = std::f32::consts::TAU * j as f32 / segs as f32;
                v.push(Vec3::new(
                    th.cos() * ph.cos(),
                    th.sin(),
                    -th.cos() * ph.sin(),
                ));
            }
        }
        let mut idx = Vec::new();
        for i in 0..rings {
            for j in 0..segs {
                let (a, b) = (i * segs + j, i * segs + (j + 1) % segs);
                let (c, d) = (a + segs, b + segs);
                idx.extend([a, b, d, a, d, c].map(|x| x as u32));
            }
        }
        (v, idx)
    }

    #[test]
    fn open_hemisphere_is_half_on_its_base() {
        // Every ray from a point strictly inside the base polygon (y = 0)
        // going upward leaves the (hemisphere + flat cap) polyhedron once
        // through the hemisphere, and no downward ray meets it: the
        // hemisphere subtends exactly 2π, so w = ½. Far away it tends to 0;
        // inside the dome it is above ½.
        let (v, idx) = hemisphere();
        // Orientation check: outward faces give w = +½.
        for p in [
            Vec3::ZERO,
            Vec3::new(0.3, 0.0, -0.2),
            Vec3::new(-0.5, 0.0, 0.5),
        ] {
            assert!(
                (winding_number(&v, &idx, p) - 0.5).abs() < 1e-4,
                "{p}: {}",
                winding_number(&v, &idx, p)
            );
        }
        assert!(winding_number(&v, &idx, Vec3::new(0.0, 0.5, 0.0)) > 0.5 + 0.1);
        assert!(winding_number(&v, &idx, Vec3::new(0.0, -0.5, 0.0)) < 0.5 - 0.1);
        assert!(winding_number(&v, &idx, Vec3::splat(1000.0)).abs() < 1e-5);
    }

    #[test]
    fn single_triangle_half_space() {
        // Seen from just off its interior, a triangle fills half the sphere of
        // directions: Ω → ±2π, w → ±½ as the offset ε → 0, a jump of 1 across
        // it (positive on the side opposite the CCW normal +Z); mirroring
        // through the plane negates Ω exactly, so w(−ε) = −w(+ε). The deficit
        // from ½ is O(ε) (ε = 1e-4 here). In its plane outside it, Ω = 0.
        let (a, b, c) = (Vec3::ZERO, Vec3::X, Vec3::Y);
        let (pos, idx) = (vec![a, b, c], vec![0u32, 1, 2]);
        let centre = (a + b + c) / 3.0;
        let below = winding_number(&pos, &idx, centre - Vec3::Z * 1e-4);
        let above = winding_number(&pos, &idx, centre + Vec3::Z * 1e-4);
        assert!(
            (below - 0.5).abs() < 1e-3 && (above + 0.5).abs() < 1e-3,
            "{below} {above}"
        );
        assert!((below + above).abs() < 1e-7);
        assert_eq!(winding_number(&pos, &idx, Vec3::new(2.0, 2.0, 0.0)), 0.0);
        // A triangle seen from its vertex: finite (zero) solid angle.
        assert!(triangle_solid_angle(a, a, b, c).is_finite());
        // Octant check: the triangle (X, Y, Z) seen from the origin covers one
        // octant, Ω = 4π/8 = π/2, positive (origin is opposite its normal).
        let o = triangle_solid_angle(Vec3::ZERO, Vec3::X, Vec3::Y, Vec3::Z);
        assert!((o - std::f64::consts::FRAC_PI_2).abs() < 1e-12, "{o}");
    }

    #[test]
    fn fast_winding_matches_brute_force() {
        // The dipole approximation must agree with the exact sum to the
        // documented accuracy (β = 3: < 0.02) away from the surface, and exactly classify points
        // (w > ½ inside) on a closed sphere, a box and an open hemisphere.
        let mut r = Rng(52);
        let meshes = [
            icosphere(3, 1.0),
            cuboid(Vec3::new(0.4, 0.7, 0.3)),
            hemisphere(),
        ];
        for (v, idx) in &meshes {
            let bvh = TriangleBvh::new(v, idx);
            for _ in 0..400 {
                let p = r.vec3(1.6);
                let d = bvh.closest_point(p).unwrap().distance();
                if d < 0.02 {
                    continue;
                }
                let exact = winding_number(v, idx, p);
                let fast = bvh.winding_number_fast(p, 3.0);
                assert!(
                    (exact - fast).abs() < 0.02,
                    "{p}: exact {exact} fast {fast}"
                );
                if (exact - 0.5).abs() > 0.05 {
                    assert_eq!(exact > 0.5, fast > 0.5);
                }
            }
        }
        assert_eq!(
            TriangleBvh::new(&[], &[]).winding_number_fast(Vec3::ZERO, 2.0),
            0.0
        );
    }

    #[test]
    fn signed_distance_of_a_box_is_analytic() {
        // A box is exact as 12 triangles: signed distance = the box SDF,
        // max-norm inside (negative), Euclidean outside.
        let h = Vec3::new(0.4, 0.7, 0.3);
        let (v, idx) = cuboid(h);
        let bvh = TriangleBvh::new(&v, &idx);
        let mut r = Rng(53);
        for _ in 0..500 {
            let p = r.vec3(1.2);
            let q = p.abs() - h;
            let sdf = q.max(Vec3::ZERO).length() + q.max_element().min(0.0);
            let (d, _) = bvh.signed_distance(p).unwrap();
            assert!((d - sdf).abs() < 1e-5, "{p}: {d} vs {sdf}");
            assert!((bvh.winding_number_exact(p) - winding_number(&v, &idx, p)).abs() < 1e-6);
        }
        assert!(TriangleBvh::new(&[], &[])
            .signed_distance(Vec3::ZERO)
            .is_none());
    }
}
