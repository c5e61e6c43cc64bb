//! The evaluation's penetration measures on an [`EvalMesh`], computed with
//! a few union BVHs instead of one winding-number query per target region.
//!
//! Winding numbers add over triangle sets, so the winding number of "the
//! rest of the body except the left arm" is that of the whole labelled body
//! minus that of the left arm's regions, and "the other digits and the
//! palms" is that of both hands minus the query's own digit (and own palm
//! and back of hand for a first segment). Per posed frame three union BVHs
//! are rebuilt (whole body, each arm); a query vertex then costs two fast
//! winding evaluations (arms) or one plus a few small per-region ones
//! (fingers), each Barnes–Hut over one hierarchy, instead of one per region
//! (~60). The result is the same measure as
//! [`crate::metrics::region_penetration`] with the same target sets (to the
//! fast winding number's error, < 0.02 away from the surface, with the
//! exact sum taken within 0.1 of ½).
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
    body_tris: Vec<u32>,
    arm_tris: [Vec<u32>; 2],
    hand_tris: Vec<u32>,
    body: TriangleBvh,
    arm: [TriangleBvh; 2],
    hands: TriangleBvh,
}

/// Where hand and forearm vertices went in: `(query region, nearest target
/// region)` → (inside vertex count over the evaluated frames, deepest cm).
pub type PenetrationBreakdown = BTreeMap<(u16, u16), (usize, f32)>;

impl PenetrationBvhs {
    /// The triangle sets of `mesh` (whole labelled body, each arm, both
    /// hands with their fingers), unbuilt.
    pub fn new(mesh: &EvalMesh) -> Self {
        let mut s = Self::default();
        for r in Region::ALL {
            let tris = mesh.regions.region_triangles(r.code());
            if tris.is_empty() {
                continue;
            }
            s.body_tris.extend_from_slice(tris);
            for side in Side::BOTH {
                if on_arm(r, side) {
                    s.arm_tris[side_index(side)].extend_from_slice(tris);
                }
            }
            if r.finger().is_some() || is_hand(r) {
                s.hand_tris.extend_from_slice(tris);
            }
        }
        s
    }

    /// Rebuilds the union BVHs for `positions` (the mesh's last pose).
    pub fn update(&mut self, positions: &[Vec3]) {
        self.body.rebuild(positions, &self.body_tris);
        for k in 0..2 {
            self.arm[k].rebuild(positions, &self.arm_tris[k]);
        }
        self.hands.rebuild(positions, &self.hand_tris);
    }

    /// Hand and forearm vertices of both arms inside the rest of the body
    /// (every labelled region not on the same arm), for the mesh's last
    /// pose; each inside vertex is added to `breakdown`.
    pub fn arms(&self, mesh: &EvalMesh, breakdown: &mut PenetrationBreakdown) -> PenetrationReport {
        let mut rep = PenetrationReport::default();
        for side in Side::BOTH {
            let minus = [&self.arm[side_index(side)]];
            for q in arm_regions(side) {
                rep.merge(self.query(
                    mesh,
                    q.code(),
                    &self.body,
                    &minus,
                    |r| !on_arm(r, side),
                    Some(breakdown),
                ));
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
            let mut minus: Vec<&TriangleBvh> = (0..3)
                .filter_map(|k| {
                    mesh.regions
                        .region_bvh(Region::finger_segment(side, digit, k).code())
                })
                .collect();
            if seg == 0 {
                for h in [Region::PalmL, Region::BackOfHandL] {
                    minus.extend(mesh.regions.region_bvh(Region::sided(h, side).code()));
                }
            }
            let target = |r: Region| match r.finger() {
                Some((s, d, _)) => !(s == side && d == digit),
                None => is_hand(r) && !(seg == 0 && r.side() == Some(side)),
            };
            rep.merge(self.query(mesh, q.code(), &self.hands, &minus, target, None));
        }
        any.then_some(rep)
    }

    /// Vertices of `query` inside `plus − Σ minus` (winding ≥ ½); depth to
    /// the nearest region with `is_target`.
    fn query(
        &self,
        mesh: &EvalMesh,
        query: u16,
        plus: &TriangleBvh,
        minus: &[&TriangleBvh],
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
            let mut w = plus.winding_number_fast(p, 3.0)
                - minus
                    .iter()
                    .map(|b| b.winding_number_fast(p, 3.0))
                    .sum::<f32>();
            if (w - 0.5).abs() < 0.1 {
                w = plus.winding_number_exact(p)
                    - minus.iter().map(|b| b.winding_number_exact(p)).sum::<f32>();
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
            if rep.deepest_vertex.is_none() || depth_cm > rep.max_depth_cm {
                rep.max_depth_cm = depth_cm;
                rep.deepest_vertex = Some(v);
            }
            if let (Some(bd), Some(into)) = (breakdown.as_deref_mut(), into) {
                let e = bd.entry((query, into)).or_default();
                e.0 += 1;
                e.1 = e.1.max(depth_cm);
            }
        }
        rep.inside_share = if rep.query_vertices > 0 {
            rep.inside_vertices as f32 / rep.query_vertices as f32
        } else {
            0.0
        };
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
        let centroid = |r: Region| {
            let v = mesh.regions.region_vertices(r.code());
            v.iter().map(|&i| mesh.positions[i as usize]).sum::<Vec3>() / v.len() as f32
        };
        let towards_mid = centroid(Region::Belly) - centroid(Region::ForearmR);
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
                want.merge(region_penetration(&mesh.regions, &mesh.positions, q.code(), |r| {
                    Region::from_code(r).is_some_and(|r| !on_arm(r, side))
                }));
            }
        }
        assert_eq!(got.query_vertices, want.query_vertices);
        assert!(want.inside_vertices > 20, "the shift puts the arm inside: {want:?}");
        let diff = got.inside_vertices.abs_diff(want.inside_vertices);
        assert!(diff * 100 <= want.inside_vertices, "{got:?} vs {want:?}");
        assert!((got.max_depth_cm - want.max_depth_cm).abs() < 0.5, "{got:?} vs {want:?}");
        // The breakdown accounts for every inside vertex, all on the right.
        assert_eq!(bd.values().map(|e| e.0).sum::<usize>(), got.inside_vertices);
        let deepest = bd.values().map(|e| e.1).fold(0.0, f32::max);
        assert_eq!(deepest, got.max_depth_cm);
        assert!(bd.keys().all(|&(q, _)| Region::from_code(q).unwrap().side() == Some(Side::Right)));
    }
}
