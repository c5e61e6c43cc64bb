//! The evaluation's penetration measures on an [`EvalMesh`], computed with
//! a few union BVHs instead of one winding-number query per target region.
//!
//! Winding numbers add over triangle sets, so the winding number of a
//! target set can be evaluated on one hierarchy over all of it. Per posed
//! frame four union BVHs are rebuilt: for each arm, "the rest of the body"
//! (every labelled region not on that arm: the hand and forearm target),
//! and for each hand, "the other hand" (its fingers, palm and back). An arm
//! vertex then costs one Barnes–Hut evaluation over a target it is usually
//! far from (cheap dipole terms) instead of ~60 per-region ones; a finger
//! vertex costs one for the other hand plus the per-region ones of its own
//! hand's other digits (and palm). The result is the same measure as
//! [`crate::metrics::region_penetration`] with the same target sets (to the
//! fast winding number's error, < 0.02 away from the surface, with the
//! exact sum taken within 0.1 of ½). Unions that contain the query point's
//! own surface are avoided on purpose: a point on a hierarchy's surface
//! opens its near field down to exact per-triangle solid angles.
//!
//! The hand and forearm measure also keeps a breakdown: for every inside
//! vertex, the query region and the target region nearest to it (where the
//! vertex went in), so a figure can be traced to "forearm in belly" or
//! "elbow in hips".

use std::collections::BTreeMap;

use glam::Vec3;

use crate::generate::Region;
use crate::geometry::TriangleBvh;
use crate::metrics::PenetrationReport;
use crate::skeleton::Side;

use super::mesh::EvalMesh;

/// The hand and forearm query regions of `side`: elbow, forearm, palm and
/// back of the hand.
pub fn arm_regions(side: Side) -> [Region; 4] {
    let s = |r| Region::sided(r, side);
    [
        s(Region::ElbowL),
        s(Region::ForearmL),
        s(Region::PalmL),
        s(Region::BackOfHandL),
    ]
}

/// Whether `r` is on the arm of `side` (upper arm to fingertips): the
/// regions an arm query is *not* tested against.
pub fn on_arm(r: Region, side: Side) -> bool {
    if let Some((s, _, _)) = r.finger() {
        return s == side;
    }
    arm_regions(side).contains(&r) || r == Region::sided(Region::UpperArmL, side)
}

/// Palm or back of either hand.
pub fn is_hand(r: Region) -> bool {
    matches!(
        r,
        Region::PalmL | Region::PalmR | Region::BackOfHandL | Region::BackOfHandR
    )
}

fn side_index(side: Side) -> usize {
    match side {
        Side::Left => 0,
        Side::Right => 1,
    }
}

/// Union BVHs of one mesh for the penetration queries (topology fixed at
/// construction; [`PenetrationBvhs::update`] per posed frame).
#[derive(Clone, Debug, Default)]
pub struct PenetrationBvhs {
    rest_tris: [Vec<u32>; 2],
    hand_tris: [Vec<u32>; 2],
    rest: [TriangleBvh; 2],
    hand: [TriangleBvh; 2],
}

/// Where hand and forearm vertices went in: `(query region, nearest target
/// region)` → (inside vertex count over the evaluated frames, deepest cm).
pub type PenetrationBreakdown = BTreeMap<(u16, u16), (usize, f32)>;

impl PenetrationBvhs {
    /// The triangle sets of `mesh` (per side: the rest of the body, the
    /// hand with its fingers), unbuilt.
    pub fn new(mesh: &EvalMesh) -> Self {
        let mut s = Self::default();
        for r in Region::ALL {
            let tris = mesh.regions.region_triangles(r.code());
            if tris.is_empty() {
                continue;
            }
            for side in Side::BOTH {
                let k = side_index(side);
                if !on_arm(r, side) {
                    s.rest_tris[k].extend_from_slice(tris);
                }
                let of_hand = match r.finger() {
                    Some((rs, _, _)) => rs == side,
                    None => is_hand(r) && r.side() == Some(side),
                };
                if of_hand {
                    s.hand_tris[k].extend_from_slice(tris);
                }
            }
        }
        s
    }

    /// Updates the union BVHs for `positions` (the mesh's last pose): built
    /// on the first call (best in the bind pose), refitted after.
    pub fn update(&mut self, positions: &[Vec3]) {
        for k in 0..2 {
            self.rest[k].refit(positions, &self.rest_tris[k]);
            self.hand[k].refit(positions, &self.hand_tris[k]);
        }
    }

    /// Hand and forearm vertices of both arms inside the rest of the body
    /// (every labelled region not on the same arm), for the mesh's last
    /// pose; each inside vertex is added to `breakdown`.
    pub fn arms(&self, mesh: &EvalMesh, breakdown: &mut PenetrationBreakdown) -> PenetrationReport {
        let mut rep = PenetrationReport::default();
        for side in Side::BOTH {
            let plus = [&self.rest[side_index(side)]];
            for q in arm_regions(side) {
                rep.merge(self.query(mesh, q.code(), &plus, |r| !on_arm(r, side), Some(breakdown)));
            }
        }
        rep
    }

    /// Finger-segment vertices inside the other digits (both hands) and the
    /// palms and backs of the hands, except a first segment against its own
    /// hand, for the mesh's last pose. `None` when the mesh has no finger
    /// region.
    pub fn fingers(&self, mesh: &EvalMesh) -> Option<PenetrationReport> {
        let mut rep = PenetrationReport::default();
        let mut any = false;
        for q in Region::ALL {
            let Some((side, digit, seg)) = q.finger() else {
                continue;
            };
            if !mesh.has_region(q.code()) {
                continue;
            }
            any = true;
            let target = |r: Region| match r.finger() {
                Some((s, d, _)) => !(s == side && d == digit),
                None => is_hand(r) && !(seg == 0 && r.side() == Some(side)),
            };
            // The other hand as one hierarchy, the own hand's targets per
            // region.
            let other = match side {
                Side::Left => &self.hand[1],
                Side::Right => &self.hand[0],
            };
            let mut plus: Vec<&TriangleBvh> = vec![other];
            plus.extend(
                Region::ALL
                    .iter()
                    .filter(|r| target(**r))
                    .filter(|r| match r.finger() {
                        Some((s, _, _)) => s == side,
                        None => r.side() == Some(side),
                    })
                    .filter_map(|r| mesh.regions.region_bvh(r.code())),
            );
            rep.merge(self.query(mesh, q.code(), &plus, target, None));
        }
        any.then_some(rep)
    }

    /// Vertices of `query` inside the union of `plus` (winding ≥ ½); depth
    /// to the nearest region with `is_target`.
    fn query(
        &self,
        mesh: &EvalMesh,
        query: u16,
        plus: &[&TriangleBvh],
        is_target: impl Fn(Region) -> bool,
        mut breakdown: Option<&mut PenetrationBreakdown>,
    ) -> PenetrationReport {
        let positions = &mesh.positions;
        let verts = mesh.regions.region_vertices(query);
        let mut rep = PenetrationReport {
            query_vertices: verts.len(),
            ..Default::default()
        };
        let targets: Vec<(u16, &TriangleBvh)> = Region::ALL
            .iter()
            .filter(|r| r.code() != query && is_target(**r))
            .filter_map(|r| Some((r.code(), mesh.regions.region_bvh(r.code())?)))
            .filter(|(_, b)| !b.is_empty())
            .collect();
        if targets.is_empty() {
            return rep;
        }
        for &v in verts {
            let p = positions[v as usize];
            let mut w: f32 = plus.iter().map(|b| b.winding_number_fast(p, 3.0)).sum();
            if (w - 0.5).abs() < 0.1 {
                w = plus.iter().map(|b| b.winding_number_exact(p)).sum();
            }
            if !(w >= 0.5) {
                continue;
            }
            rep.inside_vertices += 1;
            let mut best = f32::INFINITY;
            let mut into = None;
            for &(code, b) in &targets {
                if let Some(h) = b.closest_point_within(p, best) {
                    best = h.distance();
                    into = Some(code);
                }
            }
            let depth_cm = if best.is_finite() { best * 100.0 } else { 0.0 };
            rep.note_inside_depth(v, depth_cm);
            if let (Some(bd), Some(into)) = (breakdown.as_deref_mut(), into) {
                let e = bd.entry((query, into)).or_default();
                e.0 += 1;
                e.1 = e.1.max(depth_cm);
            }
        }
        rep.update_share();
        rep
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::generate::{generate, Morphology};
    use crate::metrics::region_penetration;
    use crate::skeleton::map_humanoid;

    #[test]
    fn unions_count_what_the_per_region_sum_counts() {
        // Winding numbers add over triangle sets, so "whole body minus the
        // arm" must classify every vertex as the per-region sum over the
        // same target set does (up to the fast approximation, which both
        // refine exactly near ½). The ogre's right arm is moved so that its
        // forearm's centroid is the belly's: part of it is inside the trunk.
        let body = generate(&Morphology::preset("ogre").unwrap(), "ogre").unwrap();
        let av = &body.avatar;
        let map = map_humanoid(&av.skeleton, &av.humanoid_hints, None).unwrap();
        let mut mesh = EvalMesh::new(av, &map).unwrap();
        fn centroid(mesh: &EvalMesh, r: Region) -> Vec3 {
            let v = mesh.regions.region_vertices(r.code());
            v.iter().map(|&i| mesh.positions[i as usize]).sum::<Vec3>() / v.len() as f32
        }
        let towards_mid = centroid(&mesh, Region::Belly) - centroid(&mesh, Region::ForearmR);
        for (p, &l) in mesh.positions.iter_mut().zip(&mesh.labels) {
            if Region::from_code(l).is_some_and(|r| on_arm(r, Side::Right)) {
                *p += towards_mid;
            }
        }
        mesh.regions.update(&mesh.positions).unwrap();
        let mut u = PenetrationBvhs::new(&mesh);
        u.update(&mesh.positions);
        let mut bd = PenetrationBreakdown::new();
        let got = u.arms(&mesh, &mut bd);
        let mut want = PenetrationReport::default();
        for side in Side::BOTH {
            for q in arm_regions(side) {
                want.merge(region_penetration(
                    &mesh.regions,
                    &mesh.positions,
                    q.code(),
                    |r| Region::from_code(r).is_some_and(|r| !on_arm(r, side)),
                ));
            }
        }
        assert_eq!(got.query_vertices, want.query_vertices);
        assert!(
            want.inside_vertices > 20,
            "the shift puts the arm inside: {want:?}"
        );
        let diff = got.inside_vertices.abs_diff(want.inside_vertices);
        assert!(diff * 100 <= want.inside_vertices, "{got:?} vs {want:?}");
        assert!(
            (got.max_depth_cm - want.max_depth_cm).abs() < 0.5,
            "{got:?} vs {want:?}"
        );
        // The breakdown accounts for every inside vertex, all on the right.
        assert_eq!(bd.values().map(|e| e.0).sum::<usize>(), got.inside_vertices);
        let deepest = bd.values().map(|e| e.1).fold(0.0, f32::max);
        assert_eq!(deepest, got.max_depth_cm);
        assert!(bd
            .keys()
            .all(|&(q, _)| Region::from_code(q).unwrap().side() == Some(Side::Right)));

        // Fingers: the right arm moved again so that the right palm's
        // centroid is the left palm's: the two hands overlap, and the
        // unions (other hand + own hand per region) must count what the
        // per-region sum counts.
        let shift = centroid(&mesh, Region::PalmL) - centroid(&mesh, Region::PalmR);
        for (p, &l) in mesh.positions.iter_mut().zip(&mesh.labels) {
            if Region::from_code(l).is_some_and(|r| on_arm(r, Side::Right)) {
                *p += shift;
            }
        }
        mesh.regions.update(&mesh.positions).unwrap();
        u.update(&mesh.positions);
        let got = u.fingers(&mesh).unwrap();
        let mut want = PenetrationReport::default();
        for q in Region::ALL {
            let Some((side, digit, seg)) = q.finger() else {
                continue;
            };
            want.merge(region_penetration(
                &mesh.regions,
                &mesh.positions,
                q.code(),
                |r| {
                    let Some(r) = Region::from_code(r) else {
                        return false;
                    };
                    match r.finger() {
                        Some((s, d, _)) => !(s == side && d == digit),
                        None => is_hand(r) && !(seg == 0 && r.side() == Some(side)),
                    }
                },
            ));
        }
        assert!(want.inside_vertices > 20, "the hands overlap: {want:?}");
        let diff = got.inside_vertices.abs_diff(want.inside_vertices);
        assert!(diff * 100 <= want.inside_vertices, "{got:?} vs {want:?}");
        assert!(
            (got.max_depth_cm - want.max_depth_cm).abs() < 0.5,
            "{got:?} vs {want:?}"
        );
    }
}
